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
           violation: str | None = None, scenario_args: dict | None = None) -> dict:
    """The trace as ITF: each state carries the step that led to it (`action_taken`)."""
    out_states = []
    for i, s in enumerate(states):
        rec = {"#meta": {"index": i}, **state_to_itf(scn, s)}
        rec["action_taken"] = step_to_itf(scn, steps[i - 1]) if i else {"name": "init"}
        out_states.append(rec)
    return {"#meta": {"format": "ITF", "source": "promisecheck", "scenario": scn.name,
                      "scenario_args": scenario_args or {}, "violation": violation},
            "vars": ["now", "ended", "facts", "agents", "locks", "promises", "action_taken"],
            "states": out_states}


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


def step_from_itf(scn: Scenario, rec: dict, where: str) -> Step:
    try:
        name = rec["name"]
        agent = None if rec.get("agent") is None else scn.agents.index(rec["agent"])
        choice = []
        for k, v in rec.get("choice", {}).items():
            if k == "goal":
                slots = scn.agent_slots[agent] if agent is not None else range(len(scn.slots))
                v = next(i for i in slots if scn.slots[i].name == v)
            choice.append((k, v))
    except (KeyError, ValueError, StopIteration, TypeError) as exc:
        raise InputError(f"{where}: cannot read the step {rec!r} ({exc!s})") from None
    return Step(name, agent, tuple(choice))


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
    p = Path(path)
    try:
        doc = json.loads(p.read_text())
    except FileNotFoundError:
        raise InputError("no such file", source=str(p)) from None
    except json.JSONDecodeError as exc:
        raise InputError(f"not JSON: {exc.msg}", source=str(p), line=exc.lineno,
                         column=exc.colno) from None
    if not isinstance(doc, dict) or "states" not in doc or "#meta" not in doc:
        raise InputError("not an ITF trace (expected an object with '#meta' and 'states')",
                         source=str(p), line=1)
    return doc
