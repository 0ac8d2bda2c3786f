"""The explicit search's proof as a file: a closed set of state classes, re-checked by two solvers.

When the explicit search (proofs/explicit.py) exhausts its states and no property is violated,
its certificate is the set it visited, read on the encoding: members P₁ … Pₙ, each a predicate
over one state's variables (the state itself, or for the search with times relative to now its
class, proofs/timeshift.py `state_is`), and for each member the members its successors lie in.
With I = P₁ ∨ … ∨ Pₙ the conditions are those of any inductive invariant
(proofs/certificate.py) —

    Init ⇒ I,   Pᵤ ∧ T ⇒ ∨_{v ∈ next(u)} Pᵥ′ for every u,   Pᵤ ⇒ ¬bad_state,   Pᵤ ∧ T ⇒ ¬bad_step

— asked one member at a time: the successor lists only choose the questions (a wrong list
makes a condition fail, never pass).  `check_closed_set` asks every question of a fresh z3
solver (`member_solver`), then of Yices 2 (incremental runs of a few dozen members, T
applied to each member's values: proofs/certificate.py `yices_check_goals`); the set
counts only when both say unsat throughout.  The questions of different members are
independent, so with `workers` > 1 consecutive parts of the set are asked in forked
processes (`in_parts`; `check --workers`, `certify --workers`).

The file (`check --certificates DIR` writes DIR/PROPERTY.cert.json, `promisecheck certify FILE`
re-checks it) holds the members as SMT-LIB2 over state 0's variable names, the successor
lists, which system they are over (the plain encoding with its `max_now`, or `HorizonSystem`
with its horizon) and the scenario's arguments; nothing of the executive or the search is
needed to check it.
"""
from __future__ import annotations

import json
import multiprocessing as mp
import queue
import signal
import time
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

import z3

from promisecheck.model.errors import InputError, PromisecheckError
from promisecheck.proofs.certificate import (
    Condition,
    Renaming,
    read_assertions,
    yices_check_condition,
    yices_check_goals,
)
from promisecheck.proofs.processes import stop_processes
from promisecheck.proofs.verdict import INTERRUPT_REASONS

KIND = "closed-set"


@dataclass
class ClosedSetCertificate:
    """`member_texts()`: SMT-LIB2 scripts whose asserts, in order, are the members (one script,
    or one per part when processes certified the set in parts); `nexts[u]`: the indices of the
    members u's successors lie in; `init`: the member the initial state is in (None: the
    initial predicate is asked against the whole set); `system`: {"system": "plain",
    "max_now": m} or {"system": "horizon", "horizon": h}, plus "monitors"."""
    properties: tuple[str, ...]
    engine: str
    members_z: tuple[bytes, ...]
    """The members' SMT-LIB2 texts, zlib-compressed (a verdict crosses processes with them)."""
    nexts: list[list[int]]
    init: int | None
    system: dict
    checks: dict[str, str] = field(default_factory=dict)

    @classmethod
    def of(cls, properties: tuple[str, ...], engine: str, texts: str | Sequence[str],
           nexts: list[list[int]], init: int | None, system: dict,
           checks: dict[str, str] | None = None) -> "ClosedSetCertificate":
        texts = [texts] if isinstance(texts, str) else list(texts)
        return cls(properties, engine, tuple(zlib.compress(t.encode(), 1) for t in texts), nexts,
                   init, system, dict(checks or {}))

    def member_texts(self) -> list[str]:
        return [zlib.decompress(z).decode() for z in self.members_z]

    @property
    def confirmed(self) -> bool:
        return bool(self.checks) and all(v == "unsat" for v in self.checks.values())

    def readable(self) -> list[str]:
        """What the certificate is, in a few lines (the file's `readable`)."""
        links = sum(len(x) for x in self.nexts)
        where = (f"the plain encoding (exact to time {self.system.get('max_now')})"
                 if self.system.get("system") == "plain"
                 else f"HorizonSystem (every state up to time {self.system.get('horizon')})")
        classes = "state classes (times relative to now)" if self.engine == "bfs-relative" \
            else "states"
        first = "the initial state is member " + (str(self.init) if self.init is not None
                                                   else "one of them")
        return [f"a closed set of {self.size} {classes} over {where}, {links} successor links; "
                f"{first}"]

    @property
    def size(self) -> int:
        return len(self.nexts)


def members_smt2(members: list[z3.BoolRef]) -> str:
    s = z3.Solver()
    s.add(*members)
    return s.to_smt2()


def closed_set_system(desc: dict, scn: Any, source: str = "certificate") -> Any:
    """The symbolic system a certificate's members are over, rebuilt from its description."""
    from promisecheck.proofs.system import HorizonSystem, ScenarioSystem
    monitors = desc.get("monitors", True)
    kind = desc.get("system")
    if not isinstance(monitors, bool):
        raise InputError("#system.monitors must be true or false", source=source)
    if kind == "plain":
        m = desc.get("max_now")
        if m is not None and (not isinstance(m, int) or isinstance(m, bool) or m < 0):
            raise InputError("#system.max_now must be a non-negative integer or null", source=source)
        return ScenarioSystem(scn, m, monitors=monitors)
    if kind == "horizon":
        h = desc.get("horizon")
        if not isinstance(h, int) or isinstance(h, bool) or h < 0:
            raise InputError("#system.horizon must be a non-negative integer", source=source)
        system = HorizonSystem(scn, h, monitors=monitors)
        if h > system.enc.w.max_now:
            raise InputError(f"#system.horizon {h} is past the encoding's exact range "
                             f"(0..{system.enc.w.max_now})", source=source)
        return system
    raise InputError(f"#system.system must be 'plain' or 'horizon', not {kind!r}", source=source)


def describe_system(system: Any) -> dict | None:
    """The description `closed_set_system` rebuilds `system` from (None: a system that is not
    built from a scenario, such as the engines' hand-written test systems, has none)."""
    from promisecheck.proofs.system import HorizonSystem, ScenarioSystem
    if not isinstance(system, ScenarioSystem):
        return None
    if isinstance(system, HorizonSystem):
        return {"system": "horizon", "horizon": system.horizon, "monitors": system.monitors}
    return {"system": "plain", "max_now": system.max_now, "monitors": system.monitors}


def check_closed_set(system: Any, cert: ClosedSetCertificate, timeout_s: float | None = 600.0,
                     progress: Callable[[int, int, float, str], None] | None = None,
                     source: str = "certificate", workers: int = 1) -> ClosedSetCertificate:
    """Ask z3, then Yices 2, every condition of the module docstring for every property of
    `cert`; `cert.checks` records each solver's worst answer.  `timeout_s` bounds each z3
    query and each Yices run.  `workers` > 1: the members are split into that many parts,
    each checked by both solvers in its own process (`in_parts`)."""
    members = [m for text in cert.member_texts() for m in read_assertions(system, text, source)]
    if len(members) != cert.size:
        raise InputError(f"{len(members)} members for {cert.size} successor lists", source=source)
    bad = [j for nx in cert.nexts for j in nx if not (isinstance(j, int) and 0 <= j < cert.size)]
    if bad or (cert.init is not None and not 0 <= cert.init < cert.size):
        raise InputError(f"a member index out of range 0..{cert.size - 1}", source=source)
    rename = Renaming(system, 0, 1)
    after = Lazy(lambda v: rename(members[v]))
    init, trans = system.init(), system.trans(0)
    start_is = members[cert.init] if cert.init is not None else z3.Or(members)
    bad_state = z3.Or([_bad(system, n, "state") for n in cert.properties])
    bad_step = z3.Or([_bad(system, n, "step") for n in cert.properties])
    z3_first = _ask(timeout_s, init, z3.Not(start_is))
    yices_first = yices_check_condition(Condition("init ⇒ I", (init,), (start_is,)), timeout_s)

    def part(lo: int, hi: int, report: Callable[[int, str], None] | None) -> tuple[str, str]:
        answer = _z3_part(members, after, cert.nexts, lo, hi, trans, bad_state, bad_step,
                          timeout_s, report)
        if report:
            report(0, "yices")
        conds = closed_set_conditions(members[lo:hi], after, cert.nexts[lo:hi], trans,
                                      bad_state, bad_step, state_vars(system))
        for c in conds:
            a = yices_check_goals(c, timeout_s, report and (lambda done: report(done, "yices")))
            if a != "unsat":
                return answer, f"{a} on {c.label}"
        return answer, "unsat"

    try:
        parts = in_parts(cert.size, workers, part, _reporting(progress, cert.size))
    except PartFailed as exc:
        cert.checks.update(z3=f"error: {exc}", yices=f"error: {exc}")
        return cert
    cert.checks["z3"] = _worst([_on(z3_first, "init ⇒ I")] + [z for z, _ in parts])
    cert.checks["yices"] = _worst([_on(yices_first, "init ⇒ I")] + [y for _, y in parts])
    return cert


def _on(answer: str, label: str) -> str:
    return answer if answer == "unsat" else f"{answer} on {label}"


def _worst(answers: list[str]) -> str:
    """The first answer that is not unsat ("unsat" itself when all are)."""
    return next((a for a in answers if a != "unsat"), "unsat")


def _reporting(progress: Callable[[int, int, float, str], None] | None, n: int
               ) -> Callable[[int, str], None] | None:
    if progress is None:
        return None
    began = time.monotonic()
    return lambda done, solver: progress(done, n, time.monotonic() - began, solver)


def _bad(system: Any, name: str, kind: str) -> z3.BoolRef:
    b = system.bad(name, kind, 0)
    return z3.BoolVal(False) if b is None else b


class Lazy:
    """A list-like of terms made on first use (`after[v]`: member v renamed to state 1);
    a process that checks a part of a closed set makes only the ones its part needs."""

    def __init__(self, make: Callable[[int], z3.BoolRef]) -> None:
        self.make, self.made = make, {}

    def __getitem__(self, i: int) -> z3.BoolRef:
        got = self.made.get(i)
        if got is None:
            got = self.made[i] = self.make(i)
        return got


def closed_set_conditions(members: Sequence[z3.BoolRef], after: Any, nexts: Sequence[list[int]],
                          trans: z3.BoolRef, bad_state: z3.BoolRef, bad_step: z3.BoolRef,
                          over: Sequence[z3.ExprRef] = ()) -> list[Condition]:
    """The conditions with one goal per member of `members` (what Yices 2 is asked; `nexts`
    are the same members' successor lists, `after[v]` member v over state 1; `over`, state
    0's variables, `state_vars`).  A claim that is False (the properties have none of that
    kind) asks nothing.  The initial condition, init ⇒ I, is asked on its own."""
    over = tuple(over)
    conds = [Condition("I ∧ T ⇒ I′", (trans,),
                       tuple(z3.Implies(p, z3.Or([after[v] for v in nx] or [z3.BoolVal(False)]))
                             for p, nx in zip(members, nexts)), over)]
    if not z3.is_false(bad_state):
        conds.append(Condition("I ⇒ P (state claims)", (),
                               tuple(z3.Implies(p, z3.Not(bad_state)) for p in members)))
    if not z3.is_false(bad_step):
        conds.append(Condition("I ∧ T ⇒ P (step claims)", (trans,),
                               tuple(z3.Implies(p, z3.Not(bad_step)) for p in members), over))
    return [c for c in conds if c.goals]


def state_vars(system: Any) -> tuple[z3.ExprRef, ...]:
    """State 0's variables of a system (of the symbolic system beneath a RelativeTimeSystem);
    () for a system that does not list them."""
    system = getattr(system, "symbolic", system)
    return tuple(system.vars_of(0)) if hasattr(system, "vars_of") else ()


def _z3_part(members, after, nexts, lo, hi, trans, bad_state, bad_step, timeout_s, report
             ) -> str:
    """"unsat" when z3 refutes every question of members lo..hi-1, else its first other
    answer."""
    last = time.monotonic()
    for u in range(lo, hi):
        if report and time.monotonic() - last > REPORT_S:
            last = time.monotonic()
            report(u - lo, "z3")
        p = members[u]
        closure = z3.Not(z3.Or([after[v] for v in nexts[u]])) if nexts[u] else z3.BoolVal(True)
        for label, query in (("I ∧ T ⇒ I′", (p, trans, closure)),
                             ("I ⇒ P (state claims)", (p, bad_state)),
                             ("I ∧ T ⇒ P (step claims)", (p, trans, bad_step))):
            if z3.is_false(query[-1]):
                continue
            answer = _ask(timeout_s, *query)
            if answer != "unsat":
                return f"{answer} on {label} (member {u})"
    return "unsat"


# ---------------------------------------------------------------------------- processes
REPORT_S = 5.0
"""Seconds between the progress reports of a part."""
MIN_PART = 50
"""No part is smaller than this many members (each part builds the terms it needs anew)."""
PARTS_PER_WORKER = 8
"""Ranges per worker: the smaller the last one, the shorter the time one worker waits for
the other (Xenonite 2 × 2, atomic locks: 4 ranges in order 10 min 54 s, 8 with the last
first 10 min 11 s, one run each; three later runs took 10 min 15 s to 11 min 08 s, so the
runs vary by as much; docs/results.md)."""


class PartFailed(PromisecheckError):
    """A process checking a part of a closed set ended without its answer (it says how)."""


def in_parts(n: int, workers: int, part: Callable[[int, int, Callable[[int, str], None] | None], Any],
             report: Callable[[int, str], None] | None = None) -> list[Any]:
    """`part(lo, hi, report)` for consecutive ranges lo..hi-1 covering 0..n-1, in order.

    With one worker (or fewer than 2 × MIN_PART members) in this process.  Else the members
    are cut into PARTS_PER_WORKER ranges per worker, and each range is checked in a forked
    process, at most `workers` at a time, the last range first and the next one starting
    where one ends (on Xenonite the later members cost more than the first: halves left one
    worker idle for minutes, and so did the costliest ranges started last).  Forked, so every
    z3 term built so far is there without pickling (what crosses back is the part's answer,
    which must pickle).  Consecutive ranges, because the search's order puts a state's
    successors near it, and a part makes only the successor terms it uses (`Lazy`).
    `report(done, solver)` hears the members the solver has done in all parts together (a
    part with Yices counts as done by z3).  Ctrl-C stops every process (KeyboardInterrupt);
    a process that dies or raises is a PartFailed."""
    workers = max(1, min(workers, n // MIN_PART))
    if workers == 1:
        return [part(0, n, report)]
    count = max(workers, min(workers * PARTS_PER_WORKER, n // MIN_PART))
    bounds = [(n * w // count, n * (w + 1) // count) for w in range(count)]
    ctx = mp.get_context("fork")
    out: mp.Queue = ctx.Queue()
    procs = [ctx.Process(target=_part_process, args=(part, lo, hi, w, out), daemon=True)
             for w, (lo, hi) in enumerate(bounds)]
    z3_done, yices_done = [0] * count, [0] * count
    results: dict[int, Any] = {}
    quiet: dict[int, int] = {}
    order = list(reversed(range(count)))     # the costlier last ranges first: a short tail
    started = 0
    try:
        while len(results) < count:
            while started < count and started - len(results) < workers:
                procs[order[started]].start()
                started += 1
            try:
                what, w, value = out.get(timeout=1.0)
            except queue.Empty:
                for w in order[:started]:            # dead, and nothing came after: failed
                    if w not in results and procs[w].exitcode is not None:
                        quiet[w] = quiet.get(w, 0) + 1
                        if quiet[w] > 2:
                            raise PartFailed(f"the process checking members {bounds[w][0]}.."
                                             f"{bounds[w][1] - 1} ended (exit code "
                                             f"{procs[w].exitcode}) without an answer") from None
                continue
            if what == "progress":
                done, solver = value
                if solver == "z3":
                    z3_done[w] = done
                else:
                    z3_done[w], yices_done[w] = bounds[w][1] - bounds[w][0], done
                if report:
                    report(sum(z3_done if solver == "z3" else yices_done), solver)
            elif what == "error":
                raise PartFailed(f"checking members {bounds[w][0]}..{bounds[w][1] - 1}: {value}")
            else:
                results[w] = value
                z3_done[w] = yices_done[w] = bounds[w][1] - bounds[w][0]
                procs[w].join(5)
    finally:
        stop_processes(procs)
    return [results[w] for w in range(count)]


def _part_process(part, lo: int, hi: int, w: int, out: mp.Queue) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)      # Ctrl-C is the parent's to handle
    try:
        value = part(lo, hi, lambda done, solver: out.put(("progress", w, (done, solver))))
    except BaseException as exc:                     # reported, never a traceback here
        out.put(("error", w, f"{type(exc).__name__}: {exc}"))
        return
    out.put(("done", w, value))


def member_solver(ctx: z3.Context | None = None) -> z3.Solver:
    """A fresh z3 solver for one question about one member: a member fixes nearly every
    variable, so propagating its values and solving its equalities before bit-blasting is
    what the question needs; z3's general QF_BV set-up does more.  On Xenonite 2 × 2 (atomic
    locks), `python benchmarks/certify_cost.py --solvers --first 1000 --count 40` and
    `--first 4000`: 0.55 and 0.67 of QF_BV's time over 40 closure questions each."""
    return z3.Then("propagate-values", "solve-eqs", "bit-blast", "sat", ctx=ctx).solver()


def _ask(timeout_s: float | None, *assertions: z3.BoolRef) -> str:
    s = member_solver()
    if timeout_s is not None:
        s.set("timeout", max(1, int(timeout_s * 1000)))
    s.add(*assertions)
    r = s.check()
    if r == z3.unknown:
        if s.reason_unknown() in INTERRUPT_REASONS:
            raise KeyboardInterrupt
        return f"unknown ({s.reason_unknown()})"
    return str(r)


# ---------------------------------------------------------------------------- files
def write_closed_set(path: str | Path, cert: ClosedSetCertificate, name: str,
                     scenario_args: dict[str, Any]) -> Path:
    """The certificate of property `name` as JSON (never overwriting a file)."""
    out = Path(path)
    if out.exists():
        raise InputError("exists; refusing to overwrite it", source=str(out))
    texts = cert.member_texts()
    doc = {"format": "promisecheck-certificate", "kind": KIND, "property": name,
           "engine": cert.engine, "scenario_args": scenario_args, "checks": cert.checks,
           "system": cert.system, "init": cert.init, "successors": cert.nexts,
           "members_smt2": texts[0] if len(texts) == 1 else texts, "readable": cert.readable()}
    out.write_text(json.dumps(doc, indent=1))
    return out


def read_closed_set(doc: dict, name: str, source: str) -> ClosedSetCertificate:
    """The certificate in a parsed file (its format already checked).  `members_smt2` is one
    SMT-LIB2 script, or a list of them whose asserts are the members in order."""
    nexts, texts, init = doc.get("successors"), doc.get("members_smt2"), doc.get("init")
    if not (isinstance(nexts, list) and nexts and all(isinstance(x, list) for x in nexts)):
        raise InputError("#successors must be a non-empty list of lists of member indices",
                         source=source)
    if isinstance(texts, str):
        texts = [texts]
    if not (isinstance(texts, list) and texts and all(isinstance(t, str) for t in texts)):
        raise InputError("#members_smt2 must be SMT-LIB2 text or a list of SMT-LIB2 texts",
                         source=source)
    if init is not None and (not isinstance(init, int) or isinstance(init, bool)):
        raise InputError("#init must be a member index or null", source=source)
    system = doc.get("system")
    if not isinstance(system, dict):
        raise InputError("#system must be an object", source=source)
    return ClosedSetCertificate.of((name,), str(doc.get("engine")), texts, nexts, init, system)


__all__ = ["ClosedSetCertificate", "check_closed_set", "closed_set_conditions", "closed_set_system",
           "describe_system", "members_smt2", "write_closed_set", "read_closed_set", "KIND",
           "Lazy", "in_parts", "PartFailed", "state_vars"]
