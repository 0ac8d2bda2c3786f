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


SOLVERS = ("incremental-bv", "incremental-smt", "fresh-bv")


class Unrolling:
    """init ∧ T(0) ∧ … ∧ T(k-1), asked "can `bad` hold?" at the current k.

    `incremental-bv` (the default) keeps one z3 QF_BV solver (bit-blasting into an incremental
    SAT solver) and guards each query by an assumption literal; `incremental-smt` does the same
    with z3's general SMT core; `fresh-bv` poses each query to a new QF_BV solver.  Measured
    side by side in benchmarks/bmc_solvers.py.  The transitions are built once in Python either
    way (Encoding.instance)."""

    def __init__(self, enc: Encoding, solver: str = "incremental-bv") -> None:
        if solver not in SOLVERS:
            raise PromisecheckError(f"unknown solver {solver!r}: expected one of {', '.join(SOLVERS)}")
        self.enc, self.mode, self.k = enc, solver, 0
        self.frames: list[z3.BoolRef] = [enc.init(enc.sv(0))]
        self.inc = (z3.SolverFor("QF_BV") if solver == "incremental-bv" else z3.Solver()
                    if solver == "incremental-smt" else None)
        if self.inc is not None:
            self.inc.add(self.frames[0])
        self.model: z3.ModelRef | None = None
        self.reason = ""

    def extend(self) -> None:
        """One more transition: k → k + 1."""
        t = self.enc.transition(self.k)
        self.frames.append(t)
        if self.inc is not None:
            self.inc.add(t)
        self.k += 1

    def check(self, bad: z3.BoolRef, label: str, seconds_left: float | None) -> z3.CheckSatResult:
        """sat (model in `self.model`), unsat, or unknown (z3's reason in `self.reason`)."""
        solver = self.inc if self.inc is not None else z3.SolverFor("QF_BV")
        if seconds_left is not None:
            solver.set("timeout", max(1, int(seconds_left * 1000)))
        if self.inc is not None:
            lit = z3.Bool(f"{label}@{self.k}")
            solver.add(z3.Implies(lit, bad))
            res = solver.check(lit)
        else:
            solver.add(*self.frames, bad)
            res = solver.check()
        self.model = solver.model() if res == z3.sat else None
        self.reason = solver.reason_unknown() if res == z3.unknown else ""
        return res


@dataclass
class _Run:
    """One bmc call's bookkeeping: what is still open, the verdicts so far, the clock."""
    scn: Scenario
    enc: Encoding
    unroll: Unrolling
    budget: float | None
    open_: list[str]
    verdicts: dict[str, Verdict] = field(default_factory=dict)
    start: float = field(default_factory=time.monotonic)

    def elapsed(self) -> float:
        return time.monotonic() - self.start

    def left(self) -> float | None:
        return None if self.budget is None else self.budget - self.elapsed()

    def out_of_time(self) -> bool:
        return self.budget is not None and self.elapsed() >= self.budget

    def why_unknown(self) -> str:
        """A solver `unknown` caused by our own time limit says so, not z3's 'canceled'."""
        if self.out_of_time() or self.unroll.reason in ("canceled", "timeout"):
            return f"time budget of {self.budget:.0f} s ran out" if self.budget else "solver timeout"
        return f"z3: {self.unroll.reason}"

    def close(self, name: str, status: str, depth: int, reason: str = "",
              trace: Counterexample | None = None) -> None:
        self.verdicts[name] = Verdict(name, status, depth, reason, trace, seconds=self.elapsed())
        self.open_.remove(name)


def bmc(scn: Scenario, properties: tuple[str, ...] = PROPERTIES, depth: int = 20,
        budget: float | None = None, progress: Callable[[Progress], None] | None = None,
        solver: str = "incremental-bv") -> dict[str, Verdict]:
    """Check each property on all paths of exactly 0..depth transitions.

    Stops a property at its first violation.  A solver `unknown`, or the time budget running
    out, ends the remaining properties as unknown with the reason and the depth reached."""
    enc = Encoding.for_depth(scn, depth)
    run = _Run(scn, enc, Unrolling(enc, solver), budget, list(properties))
    for k in range(depth + 1):
        if k > 0:
            run.unroll.extend()
        if _any_bad(run, k):
            if k > 0:
                for name in list(run.open_):
                    _check(run, name, "step", k - 1)
            for name in list(run.open_):
                _check(run, name, "state", k)
        if progress:
            progress(Progress(k, run.elapsed(), list(run.open_)))
        if not run.open_:
            break
        if run.out_of_time() and k < depth:
            for name in list(run.open_):
                run.close(name, UNKNOWN, k, f"time budget of {budget:.0f} s ran out")
            return run.verdicts
    for name in list(run.open_):
        run.close(name, HOLDS_TO_DEPTH, depth)
    return run.verdicts


def _any_bad(run: _Run, k: int) -> bool:
    """One query for all open properties at depth k (state claims at k, step claims at the
    transition into k); only when it is not unsat is each property asked on its own."""
    enc = run.enc
    bads = [c.at(enc, k) for n in run.open_ for c in CLAIMS[n] if c.kind == "state"]
    if k > 0:
        bads += [c.at(enc, k - 1) for n in run.open_ for c in CLAIMS[n] if c.kind == "step"]
    if not bads:
        return False
    return run.unroll.check(z3.Or(bads), "any_bad", run.left()) != z3.unsat


def _check(run: _Run, name: str, kind: str, at: int) -> None:
    bads = [c.at(run.enc, at) for c in CLAIMS[name] if c.kind == kind]
    if not bads:
        return
    res = run.unroll.check(z3.Or(bads), f"bad_{name}_{kind}", run.left())
    if res == z3.unsat:
        return
    depth = at + (1 if kind == "step" else 0)
    if res == z3.unknown:
        run.close(name, UNKNOWN, max(0, depth - 1), run.why_unknown())
        return
    length = at + 1 if kind == "step" else at
    steps, states, err = _replay(run.scn, run.enc, run.unroll.model, length)
    msg = None if err else _concrete_message(run.scn, name, states, steps, at, kind)
    if err or msg is None:
        why = err or "the executive does not confirm the violation on the replayed trace"
        run.close(name, UNKNOWN, max(0, depth - 1), f"counterexample rejected: {why}")
    else:
        run.close(name, VIOLATED, depth, msg, Counterexample(name, steps, states, msg))
