"""Traces that read like a program, as ITF JSON (the Apalache trace format), and their replay.

A trace is a sequence of labelled executive steps.  `describe_change` says only what changed
in one step; `format_trace` prints one line per step with its number, time, agent, goal and
those changes; `to_itf`/`from_itf` write and read the same trace as ITF JSON; `replay` runs
the steps on the executive again and checks every recorded state.
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Sequence

from promisecheck.model.errors import InputError
from promisecheck.model.executive import promises
from promisecheck.model.scenario import Scenario
from promisecheck.model.state import Mode, Outcome, Phase, State, Step
from promisecheck.proofs.replay import Compare, Replay, replay_steps
from promisecheck.properties.claims import (
    CLAIMS,
    check_run,
    claim_kinds,
    is_property,
    scope_error,
    violation_at,
)


def _atom(atom: tuple) -> str:
    return f"({atom[0]}{''.join(' ' + x for x in atom[1])})"


def goal_label(scn: Scenario, s: State, a: int | None) -> str:
    if a is None or s.agents[a].goal is None:
        return "-"
    return scn.slots[s.agents[a].goal.slot].name


def _promise_text(scn: Scenario, p) -> str:
    sign = "not " if p.negated else ""
    return f"{sign}{_atom(p.atom)}@{p.valid_at} by {scn.slots[p.goal.slot].name}@{scn.agents[p.goal.agent]}"


def describe_change(scn: Scenario, before: State, after: State) -> list[str]:
    """Only what changed: time, facts, goal modes, phases, locks, promises."""
    out: list[str] = []
    if after.now != before.now:
        out.append(f"now {before.now}→{after.now}")
    for atom in sorted(after.shared_facts - before.shared_facts):
        out.append(f"+{_atom(atom)}")
    for atom in sorted(before.shared_facts - after.shared_facts):
        out.append(f"-{_atom(atom)}")
    for a, (x, y) in enumerate(zip(before.agents, after.agents)):
        out.extend(_agent_change(scn, a, x, y))
    for r, o in sorted(after.locks - before.locks):
        out.append(f"lock {r}→{scn.agents[o]}")
    for r, o in sorted(before.locks - after.locks):
        out.append(f"unlock {r} ({scn.agents[o]})")
    pb, pa = set(promises(scn, before)), set(promises(scn, after))
    out.extend(f"promise +{_promise_text(scn, p)}" for p in sorted(pa - pb))
    out.extend(f"promise -{_promise_text(scn, p)}" for p in sorted(pb - pa))
    if after.ended and not before.ended:
        out.append("scenario ended")
    return out


def _agent_change(scn: Scenario, a: int, x, y) -> list[str]:
    who = scn.agents[a]
    out = []
    if x.phase != y.phase:
        out.append(f"{who} {Phase(x.phase).name}→{Phase(y.phase).name}")
    gx, gy = x.goal, y.goal
    if gx is not None and (gy is None or gy.slot != gx.slot):
        out.append(f"{scn.slots[gx.slot].name} deleted")
    if gy is not None:
        name = scn.slots[gy.slot].name
        if gx is None or gx.slot != gy.slot or gx.mode != gy.mode:
            old = "-" if gx is None or gx.slot != gy.slot else Mode(gx.mode).name
            extra = "" if gy.outcome == Outcome.UNKNOWN else f" ({Outcome(gy.outcome).name})"
            out.append(f"{name} {old}→{Mode(gy.mode).name}{extra}")
        if gx is not None and gx.slot == gy.slot:
            if gy.pos != gx.pos:
                out.append(f"{name} action {gy.pos}")
            if gy.running and not gx.running:
                out.append(f"{name} runs until {gy.ends_at}")
    for atom in sorted(y.local_facts - x.local_facts):
        out.append(f"{who}: +{_atom(atom)}")
    for atom in sorted(x.local_facts - y.local_facts):
        out.append(f"{who}: -{_atom(atom)}")
    if y.candidates != x.candidates and y.candidates:
        out.append(f"{who} siblings {len(y.candidates)}")
    return out


def format_trace(scn: Scenario, states: Sequence[State], steps: Sequence[Step],
                 violation: str | None = None, tail: int = 0) -> str:
    """One line per step: `#i t=T AGENT step  goal: changes`, the violated property last;
    `tail` > 0 shows only the last `tail` steps."""
    lines = [f"# {scn.name}: {len(steps)} steps"]
    first = max(0, len(steps) - tail) if tail > 0 else 0
    if first:
        lines.append(f"   … steps 0–{first - 1} not shown (--tail 0 shows all)")
    for i, (st, before, after) in enumerate(zip(steps, states, states[1:])):
        if i < first:
            continue
        who = scn.agents[st.agent] if st.agent is not None else "-"
        ch = ", ".join(f"{k}={v if k != 'goal' else scn.slots[int(v)].name}"
                       for k, v in st.choice)
        head = f"{i:>4}  t={before.now:<5} {who:<8} {st.name}({ch})"
        lines.append(f"{head:<64} {goal_label(scn, after, st.agent) if st.agent is not None else ''}")
        for c in describe_change(scn, before, after):
            lines.append(f"{'':>10}{c}")
    if violation:
        lines.append(f"VIOLATED: {violation}")
    return "\n".join(lines)


# --------------------------------------------------------------------------------------------
# ITF JSON
# --------------------------------------------------------------------------------------------

def _set(items: Sequence[Any]) -> dict:
    return {"#set": list(items)}


def state_to_itf(scn: Scenario, s: State) -> dict:
    """One ITF state: plain values, sets as #set, the lock table as #map."""
    agents = {}
    for a, ag in enumerate(s.agents):
        g = ag.goal
        agents[scn.agents[a]] = {
            "phase": Phase(ag.phase).name, "cycle_start": ag.cycle_start,
            "candidates": _set(sorted(scn.slots[i].name for i in ag.candidates)),
            "local_facts": _set(sorted(_atom(x) for x in ag.local_facts)),
            "goal": None if g is None else {
                "name": scn.slots[g.slot].name, "mode": Mode(g.mode).name,
                "outcome": Outcome(g.outcome).name, "formulated_at": g.formulated_at,
                "required": _set(sorted(g.required)), "acquired": _set(sorted(g.acquired)),
                "action": g.pos, "running": g.running, "ends_at": g.ends_at},
        }
    return {"now": s.now, "ended": s.ended,
            "facts": _set(sorted(_atom(x) for x in s.shared_facts)),
            "agents": agents,
            "locks": {"#map": [[r, scn.agents[o]] for r, o in sorted(s.locks)]},
            "promises": _set([_promise_text(scn, p) for p in promises(scn, s)])}


def step_to_itf(scn: Scenario, st: Step) -> dict:
    choice = {k: (scn.slots[int(v)].name if k == "goal" else v) for k, v in st.choice}
    return {"name": st.name, "agent": None if st.agent is None else scn.agents[st.agent],
            "choice": choice}


def to_itf(scn: Scenario, states: Sequence[State], steps: Sequence[Step],
           violation: str | None = None, scenario_args: dict | None = None,
           loop: int | None = None) -> dict:
    """The trace as ITF: each state carries the step that led to it (`action_taken`); a lasso
    sets `loop` to the index of the state the last one returns to (the ITF convention)."""
    out_states = []
    for i, s in enumerate(states):
        rec = {"#meta": {"index": i}, **state_to_itf(scn, s)}
        rec["action_taken"] = step_to_itf(scn, steps[i - 1]) if i else {"name": "init"}
        out_states.append(rec)
    return {"#meta": {"format": "ITF", "source": "promisecheck", "scenario": scn.name,
                      "scenario_args": scenario_args or {}, "violation": violation},
            "vars": ["now", "ended", "facts", "agents", "locks", "promises", "action_taken"],
            "states": out_states, **({} if loop is None else {"loop": loop})}


def write_itf(path: str | Path, doc: dict) -> Path:
    """Write without clobbering a file that is not ours: refuse to overwrite non-ITF files."""
    out = Path(path)
    if out.exists():
        try:
            old = json.loads(out.read_text())
            ours = isinstance(old, dict) and old.get("#meta", {}).get("source") == "promisecheck"
        except (json.JSONDecodeError, UnicodeDecodeError, OSError):
            ours = False
        if not ours:
            raise InputError("exists and is not a promisecheck trace; refusing to overwrite it",
                             source=str(out))
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(doc, indent=1))
    return out


CHOICE_TYPES: dict[str, type] = {"goal": str, "resource": str, "duration": int, "to": int}
"""The keys a step's `choice` may have in ITF, and the JSON type of each value."""


def step_from_itf(scn: Scenario, rec: Any, where: str, source: str = "<trace>") -> Step:
    """The Step an ITF `action_taken` names; InputError (naming `source` and `where`) when it
    is not an object with a string `name`, a known agent and a well-typed `choice`."""
    def bad(why: str) -> InputError:
        return InputError(f"{where}: {why}", source=source)
    if not isinstance(rec, dict) or not isinstance(rec.get("name"), str):
        raise bad(f"expected a step object with a string 'name', got {_short(rec)}")
    who = rec.get("agent")
    if who is not None and who not in scn.agents:
        raise bad(f"unknown agent {_short(who)}; expected one of {', '.join(scn.agents)}")
    agent = None if who is None else scn.agents.index(who)
    choice = rec.get("choice", {})
    if not isinstance(choice, dict):
        raise bad(f"'choice' must be an object, got {_short(choice)}")
    out = []
    for k, v in choice.items():
        want = CHOICE_TYPES.get(k)
        if want is None:
            raise bad(f"unknown choice {k!r}; expected one of {', '.join(CHOICE_TYPES)}")
        if not isinstance(v, want) or isinstance(v, bool):
            raise bad(f"choice {k!r} must be a {want.__name__}, got {_short(v)}")
        if k == "goal":
            slots = scn.agent_slots[agent] if agent is not None else range(len(scn.slots))
            v = next((i for i in slots if scn.slots[i].name == v), None)
            if v is None:
                raise bad(f"no goal {choice[k]!r} for agent {who}")
        out.append((k, v))
    return Step(rec["name"], agent, tuple(out))


def _short(x: Any) -> str:
    text = json.dumps(x) if not isinstance(x, str) else repr(x)
    return text if len(text) <= 60 else text[:57] + "..."


def replay(scn: Scenario, steps: Sequence[Step], expected: Sequence[dict] | None = None) -> Replay:
    """Run the steps on the executive from the initial state (proofs/replay.py); with
    `expected` ITF states, compare every one, state 0 included, and require one per state.  A
    step that is not enabled is reported as a mismatch, not raised."""
    return replay_steps(scn, steps, None if expected is None else expect_itf(scn, expected))


def expect_itf(scn: Scenario, expected: Sequence[dict]) -> Compare:
    """A compare hook: state i, written as ITF, must equal the i-th ITF state (its `#meta` and
    `action_taken` aside), every key of it."""
    def compare(i: int, s: State) -> str | None:
        if i >= len(expected):
            return f"the trace has no state {i}"
        rec = expected[i]
        want = {k: v for k, v in rec.items() if k not in ("#meta", "action_taken")}
        got = state_to_itf(scn, s)
        if got == want:
            return None
        diff = sorted(set(want) ^ set(got)) + [k for k in want if k in got and want[k] != got[k]]
        return f"state differs from the trace in {', '.join(diff)}"
    return compare


def read_itf(path: str | Path) -> dict:
    """Read a promisecheck ITF trace and check its shape (not its states: replay does that).
    Every problem is an InputError naming the file and, where it knows, what was expected."""
    p = Path(path)
    doc = _load_json(p)
    src = str(p)
    if not isinstance(doc, dict) or "states" not in doc or "#meta" not in doc:
        raise InputError("not an ITF trace (expected an object with '#meta' and 'states')",
                         source=src, line=1)
    meta = doc["#meta"]
    if not isinstance(meta, dict):
        raise InputError(f"'#meta' must be an object, got {_short(meta)}", source=src)
    if meta.get("source") != "promisecheck":
        raise InputError(f"not a promisecheck trace (#meta.source is {_short(meta.get('source'))}); "
                         "replay reads the traces `check` and `finding` write", source=src)
    for key, want in (("scenario_args", dict), ("violation", str)):
        if meta.get(key) is not None and not isinstance(meta[key], want):
            raise InputError(f"#meta.{key} must be {'an object' if want is dict else 'a string'}, "
                             f"got {_short(meta[key])}", source=src)
    _check_states(doc["states"], src)
    return doc


def _load_json(p: Path) -> Any:
    try:
        raw = p.read_bytes()
    except FileNotFoundError:
        raise InputError("no such file", source=str(p)) from None
    except IsADirectoryError:
        raise InputError("is a directory, expected an ITF trace file", source=str(p)) from None
    except OSError as exc:
        raise InputError(f"cannot read: {exc.strerror}", source=str(p)) from None
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise InputError(f"not UTF-8 text (byte {exc.start})", source=str(p)) from None
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise InputError(f"not JSON: {exc.msg}", source=str(p), line=exc.lineno,
                         column=exc.colno) from None
    except RecursionError:
        raise InputError("not JSON this reader can take: nested too deeply", source=str(p)) from None


def _check_states(states: Any, src: str) -> None:
    """`states`: a list of objects, each with an `action_taken` object; the first one's is
    `init`.  (An empty list is well-formed, and rejected by replay: it has no state 0.)"""
    if not isinstance(states, list):
        raise InputError(f"'states' must be a list of states, got {_short(states)}", source=src)
    for i, rec in enumerate(states):
        if not isinstance(rec, dict):
            raise InputError(f"states[{i}] must be an object, got {_short(rec)}", source=src)
        act = rec.get("action_taken")
        if not isinstance(act, dict):
            raise InputError(f"states[{i}].action_taken must be an object (the step that led to "
                             f"this state), got {_short(act)}", source=src)
    if states and states[0]["action_taken"].get("name") != "init":
        raise InputError("states[0].action_taken must be {\"name\": \"init\"}", source=src)


def rederive_lasso(scn: Scenario, recorded: str | None, states: list[State],
                   steps: list[Step], loop: int) -> tuple[str | None, str | None]:
    """rederive_violation for a lasso (ITF `loop`): the liveness claim re-derived on the
    replayed prefix and one turn of the cycle (proofs/lasso.py:lasso_violation)."""
    from promisecheck.proofs.lasso import lasso_violation
    if recorded is None:
        return None, "a lasso trace must record the liveness property it violates"
    name, _, _ = recorded.partition(": ")
    msg, why = lasso_violation(scn, name, states, steps, loop)
    if why:
        return None, why
    derived = f"{name}: {msg}"
    if recorded != derived:
        return derived, f"the recorded violation differs from the re-derived one: {derived}"
    return recorded, None


def rederive_violation(scn: Scenario, recorded: str | None, states: list[State],
                       steps: list[Step]) -> tuple[str | None, str | None]:
    """(the violation the claims find on the replayed trace, why the trace is rejected).

    A recorded violation "property: message" must be what `violation_at` finds for that
    property on the last state or the last step; a trace that records none must violate
    nothing anywhere (properties/claims.py:check_run)."""
    if recorded is None:
        hits = {n: h for n, h in check_run(scn, states, steps).items() if h is not None}
        if not hits:
            return None, None
        name, (i, msg) = next(iter(hits.items()))
        return f"{name}: {msg}", (f"the trace records no violation, but the replayed trace "
                                  f"violates {name} at position {i}: {msg}")
    name, _, _ = recorded.partition(": ")
    found = {n: _violation_at_end(scn, n, states, steps) for n in CLAIMS}
    other = next((f"{n}: {m}" for n, m in found.items() if m), None)
    also = f" (the replayed trace ends in {other})" if other else ""
    if not is_property(name) or scope_error(name, scn):
        return other, f"the recorded violation names no property: {_short(recorded)}{also}"
    if name not in found:   # a scoped promise claim (properties/claims.py:claims_of)
        found[name] = _violation_at_end(scn, name, states, steps)
    if found[name] is None:
        return other, (f"the trace records a violation of {name}, but the replayed states show "
                       f"none at its end{also}")
    derived = f"{name}: {found[name]}"
    if recorded != derived:
        return derived, f"the recorded violation differs from the re-derived one: {derived}"
    return recorded, None


def _violation_at_end(scn: Scenario, name: str, states: list[State], steps: list[Step]
                      ) -> str | None:
    """Property `name`'s message on the last step or the last state of a trace, or None."""
    for kind in claim_kinds(name):
        at = len(steps) - 1 if kind == "step" else len(states) - 1
        msg = violation_at(scn, name, kind, states, steps, at)
        if msg:
            return msg
    return None
