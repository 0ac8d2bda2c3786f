"""Bounded model checking with an incremental z3 solver, typed verdicts, replayed traces.

Depth k means exactly k transitions: states 0..k are checked against the state claims and
transitions 0..k-1 against the step claims.  A counterexample is decoded into executive steps
and replayed on the executive; only a trace that replays, state for state, is reported as a
violation.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable

import z3

from promisecheck.encodings.layout import decode_state, encode_state, model_values
from promisecheck.encodings.transition import Encoding
from promisecheck.model.executive import apply_step, initial_state
from promisecheck.model.errors import PromisecheckError
from promisecheck.model.scenario import Scenario
from promisecheck.model.state import State, Step
from promisecheck.properties.claims import CLAIMS, PROPERTIES

HOLDS_TO_DEPTH = "no counterexample up to depth"
VIOLATED = "violated"
UNKNOWN = "unknown"
PROVED = "proved"


@dataclass
class Counterexample:
    property: str
    steps: list[Step]
    states: list[State]
    message: str


@dataclass
class Verdict:
    """One property's result.  `depth` is the depth fully checked (or where it was violated)."""
    property: str
    status: str
    depth: int
    reason: str = ""
    trace: Counterexample | None = None
    seconds: float = 0.0

    def describe(self) -> str:
        if self.status == HOLDS_TO_DEPTH:
            return f"{HOLDS_TO_DEPTH} {self.depth}"
        if self.status == VIOLATED:
            return f"violated at depth {self.depth}: {self.reason}"
        if self.status == UNKNOWN:
            return f"unknown after depth {self.depth}: {self.reason}"
        return f"proved ({self.reason})"


@dataclass
class Progress:
    depth: int
    seconds: float
    open: list[str] = field(default_factory=list)


def _replay(scn: Scenario, enc: Encoding, model: z3.ModelRef, length: int
            ) -> tuple[list[Step], list[State], str | None]:
    """Decode transitions 0..length-1 and run them on the executive, comparing every state."""
    s = initial_state(scn)
    steps, states = [], [s]
    for t in range(length):
        step = enc.decode_step(model, t)
        try:
            s = apply_step(scn, s, step)
        except PromisecheckError as exc:
            return steps, states, f"step {t} {step.name} does not replay: {exc}"
        want = decode_state(enc.lay, model_values(enc.sv(t + 1), model))
        if s != want:
            return steps, states, f"state {t + 1} after {step.name} differs between encoding and executive"
        steps.append(step)
        states.append(s)
    return steps, states, None


def _concrete_message(scn: Scenario, name: str, states: list[State], steps: list[Step],
                      at: int, kind: str) -> str | None:
    for claim in CLAIMS[name]:
        if claim.kind != kind:
            continue
        msg = (claim.concrete(scn, states[at]) if kind == "state"
               else claim.concrete(scn, states[at], steps[at], states[at + 1]))
        if msg:
            return msg
    return None


def bmc(scn: Scenario, properties: tuple[str, ...] = PROPERTIES, depth: int = 20,
        budget: float | None = None, progress: Callable[[Progress], None] | None = None
        ) -> dict[str, Verdict]:
    """Check each property on all paths of exactly 0..depth transitions.

    Stops a property at its first violation.  A solver `unknown`, or the time budget running
    out, ends the remaining properties as unknown with the reason and the depth reached."""
    enc = Encoding(scn)
    solver = z3.Solver()
    start = time.monotonic()
    verdicts: dict[str, Verdict] = {}
    open_ = list(properties)
    solver.add(enc.init(enc.sv(0)))
    for k in range(depth + 1):
        if k > 0:
            solver.add(enc.transition(k - 1))
        if _any_bad(enc, solver, open_, k, start, budget):
            if k > 0:
                for name in list(open_):
                    _check(scn, enc, solver, name, "step", k - 1, verdicts, open_, start, budget)
            for name in list(open_):
                _check(scn, enc, solver, name, "state", k, verdicts, open_, start, budget)
        if progress:
            progress(Progress(k, time.monotonic() - start, list(open_)))
        if not open_:
            break
        if budget is not None and time.monotonic() - start > budget:
            for name in open_:
                verdicts[name] = Verdict(name, UNKNOWN, k, f"time budget of {budget:.0f} s ran out",
                                         seconds=time.monotonic() - start)
            return verdicts
    for name in open_:
        verdicts[name] = Verdict(name, HOLDS_TO_DEPTH, depth, seconds=time.monotonic() - start)
    return verdicts


def _any_bad(enc: Encoding, solver: z3.Solver, open_: list[str], k: int, start: float,
             budget: float | None) -> bool:
    """One query for all open properties at depth k (state claims at k, step claims at the
    transition into k); only when it is satisfiable is each property asked on its own."""
    bads = [c.symbolic(enc, k) for n in open_ for c in CLAIMS[n] if c.kind == "state"]
    if k > 0:
        bads += [c.symbolic(enc, k - 1) for n in open_ for c in CLAIMS[n] if c.kind == "step"]
    if not bads:
        return False
    if budget is not None:
        solver.set("timeout", max(1, int((budget - (time.monotonic() - start)) * 1000)))
    lit = z3.Bool(f"any_bad@{k}")
    solver.add(z3.Implies(lit, z3.Or(bads)))
    return solver.check(lit) != z3.unsat


def _check(scn: Scenario, enc: Encoding, solver: z3.Solver, name: str, kind: str, at: int,
           verdicts: dict[str, Verdict], open_: list[str], start: float, budget: float | None) -> None:
    bads = [c.symbolic(enc, at) for c in CLAIMS[name] if c.kind == kind]
    if not bads:
        return
    if budget is not None:
        left = budget - (time.monotonic() - start)
        solver.set("timeout", max(1, int(left * 1000)))
    lit = z3.Bool(f"bad_{name}_{kind}@{at}")
    solver.add(z3.Implies(lit, z3.Or(bads)))
    res = solver.check(lit)
    if res == z3.unsat:
        return
    depth = at + (1 if kind == "step" else 0)
    if res == z3.unknown:
        verdicts[name] = Verdict(name, UNKNOWN, max(0, depth - 1), solver.reason_unknown(),
                                 seconds=time.monotonic() - start)
        open_.remove(name)
        return
    model = solver.model()
    length = at + 1 if kind == "step" else at
    steps, states, err = _replay(scn, enc, model, length)
    msg = None if err else _concrete_message(scn, name, states, steps, at, kind)
    if err or msg is None:
        why = err or "the executive does not confirm the violation on the replayed trace"
        verdicts[name] = Verdict(name, UNKNOWN, max(0, depth - 1), f"counterexample rejected: {why}",
                                 seconds=time.monotonic() - start)
    else:
        verdicts[name] = Verdict(name, VIOLATED, depth, msg, Counterexample(name, steps, states, msg),
                                 seconds=time.monotonic() - start)
    open_.remove(name)
