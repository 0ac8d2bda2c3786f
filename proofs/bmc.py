"""Bounded model checking with an incremental z3 solver, typed verdicts, replayed traces.

Depth k means exactly k transitions: states 0..k are checked against the state claims and
transitions 0..k-1 against the step claims.  A counterexample is handed back to the system
(proofs/system.py), which replays it on the reference executive; only a trace that replays,
state for state, is reported as a violation.

An interrupt (Ctrl-C) ends the run: z3 answers a query it was interrupted in with `unknown`,
and that solver is never asked again; the verdicts reached so far are kept and every open
property becomes unknown with the reason "interrupted".
"""
from __future__ import annotations

import ctypes
import time
from dataclasses import dataclass, field
from typing import Callable

import z3

from promisecheck.encodings.layout import horizon_for_depth
from promisecheck.model.errors import PromisecheckError
from promisecheck.model.scenario import Scenario
from promisecheck.proofs.solvers import ValueModel, solve
from promisecheck.proofs.system import ScenarioSystem, SymbolicSystem
from promisecheck.proofs.verdict import (
    HOLDS_TO_DEPTH,
    INTERRUPT_REASONS,
    INTERRUPTED,
    PROVED,
    UNKNOWN,
    VIOLATED,
    Counterexample,
    Progress,
    Status,
    Verdict,
    interrupt_in_ctypes,
)
from promisecheck.properties.claims import PROPERTIES, needs_monitors

SOLVERS = ("incremental-bv", "incremental-smt", "fresh-bv", "fresh-yices", "fresh-bitwuzla")
"""z3 set-ups first (the first is the default), then other solvers of proofs/solvers.py, each
query posed afresh as SMT-LIB2 text."""
OTHER_SOLVERS = {"fresh-yices": "yices", "fresh-bitwuzla": "bitwuzla"}


NO_LIMIT = 7 * 24 * 3600.0
"""The per-query timeout handed to another solver when the run has no budget (seconds)."""


class BudgetExhausted(PromisecheckError):
    """The time budget ran out while the encoding was being built (it says where)."""


def build_watch(budget: float | None, progress: Callable[[Progress], None] | None,
                every: float = 2.0) -> Callable[[str, int, int], None]:
    """The encoding's `on_build` callback: stops the build with BudgetExhausted once `budget`
    seconds have passed, and reports what is being built every `every` seconds."""
    start = time.monotonic()
    last = [start]

    def on_build(what: str, done: int, total: int) -> None:
        now = time.monotonic()
        if budget is not None and now - start >= budget:
            raise BudgetExhausted(f"time budget of {budget:g} s ran out while building the "
                                  f"encoding ({what})")
        if progress is not None and now - last[0] >= every:
            last[0] = now
            count = f" ({done}/{total})" if total > 0 else ""
            progress(Progress(-1, now - start, [], f"{what}{count}"))
    return on_build


class Interrupted(KeyboardInterrupt):
    """z3 was interrupted in a query (Ctrl-C); its solver must not be trusted afterwards."""


class Unrolling:
    """init ∧ T(0) ∧ … ∧ T(k-1), asked "can `bad` hold?" at the current k.

    `incremental-bv` (the default) keeps one z3 QF_BV solver (bit-blasting into an incremental
    SAT solver) and guards each query by an assumption literal; `incremental-smt` does the same
    with z3's general SMT core; `fresh-bv` poses each query to a new QF_BV solver;
    `fresh-yices` and `fresh-bitwuzla` pose each query, as SMT-LIB2 text, to Yices 2 or
    Bitwuzla (proofs/solvers.py), whose values are decoded and replayed like a z3 model; they
    need a system that names its variables (`vars_of`, `step_vars`, as ScenarioSystem does).
    Measured side by side in benchmarks/bmc_solvers.py.  The transitions are built by the
    system."""

    def __init__(self, system: SymbolicSystem, solver: str = "incremental-bv") -> None:
        if solver not in SOLVERS:
            raise PromisecheckError(f"unknown solver {solver!r}: expected one of {', '.join(SOLVERS)}")
        self.system, self.mode, self.k = system, solver, 0
        self.frames: list[z3.BoolRef] = [system.init()]
        self.inc = (z3.SolverFor("QF_BV") if solver == "incremental-bv" else z3.Solver()
                    if solver == "incremental-smt" else None)
        if self.inc is not None:
            self.inc.add(self.frames[0])
        self.model: z3.ModelRef | ValueModel | None = None
        self.reason = ""
        if solver in OTHER_SOLVERS and not hasattr(system, "vars_of"):
            raise PromisecheckError(f"--solver {solver} needs a system that names its variables "
                                    "(vars_of/step_vars)")

    def extend(self) -> None:
        """One more transition: k → k + 1."""
        t = self.system.trans(self.k)
        self.frames.append(t)
        if self.inc is not None:
            self.inc.add(t)
        self.k += 1

    def check(self, bad: z3.BoolRef, label: str, seconds_left: float | None) -> z3.CheckSatResult:
        """sat (model in `self.model`), unsat, or unknown (z3's reason in `self.reason`)."""
        if self.mode in OTHER_SOLVERS:
            return self._check_other(bad, seconds_left)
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

    def _check_other(self, bad: z3.BoolRef, seconds_left: float | None) -> z3.CheckSatResult:
        wanted = [v for i in range(self.k + 1) for v in self.system.vars_of(i)]
        wanted += [v for i in range(self.k) for v in self.system.step_vars(i)]
        timeout = NO_LIMIT if seconds_left is None else max(1.0, seconds_left)
        answer = solve(OTHER_SOLVERS[self.mode], self.frames + [bad], wanted, timeout)
        self.model = ValueModel(wanted, answer.values) if answer.result == "sat" else None
        self.reason = f"{answer.solver}: {answer.reason}" if answer.result == "unknown" else ""
        return {"sat": z3.sat, "unsat": z3.unsat}.get(answer.result, z3.unknown)


@dataclass
class _Run:
    """One bmc call's bookkeeping: what is still open, the verdicts so far, the clock."""
    system: SymbolicSystem
    unroll: Unrolling | None
    budget: float | None
    open_: list[str]
    verdicts: dict[str, Verdict] = field(default_factory=dict)
    start: float = field(default_factory=time.monotonic)
    checked: int = -1            # the last depth whose queries all came back

    def elapsed(self) -> float:
        return time.monotonic() - self.start

    def left(self) -> float | None:
        return None if self.budget is None else self.budget - self.elapsed()

    def out_of_time(self, slack: float = 0.0) -> bool:
        return self.budget is not None and self.elapsed() >= self.budget - slack

    def ask(self, bad: z3.BoolRef, label: str) -> z3.CheckSatResult:
        """unroll.check, except that an interrupted query raises Interrupted: its answer, and
        the solver's later ones, are never used."""
        res = self.unroll.check(bad, label, self.left())
        if (res == z3.unknown and self.unroll.reason in INTERRUPT_REASONS
                and not self.out_of_time(slack=0.05)):
            raise Interrupted(f"z3: {self.unroll.reason}")
        return res

    def why_unknown(self) -> str:
        """A solver `unknown` caused by our own time limit says so, not z3's 'canceled'."""
        if self.out_of_time(slack=0.05) or self.unroll.reason in ("canceled", "timeout"):
            return f"time budget of {self.budget:.0f} s ran out" if self.budget else "solver timeout"
        if self.unroll.mode in OTHER_SOLVERS:
            return self.unroll.reason
        return f"z3: {self.unroll.reason}"

    def close(self, name: str, status: Status, depth: int, reason: str = "",
              trace: Counterexample | None = None) -> None:
        self.verdicts[name] = Verdict(name, status, depth, reason, trace, seconds=self.elapsed())
        self.open_.remove(name)

    def close_open(self, status: Status, depth: int, reason: str = "") -> dict[str, Verdict]:
        for name in list(self.open_):
            self.close(name, status, depth, reason)
        return self.verdicts


def bmc(scn: Scenario, properties: tuple[str, ...] = PROPERTIES, depth: int = 20,
        budget: float | None = None, progress: Callable[[Progress], None] | None = None,
        solver: str = "incremental-bv") -> dict[str, Verdict]:
    """Check each property of the scenario on all paths of exactly 0..depth transitions
    (bmc_system on ScenarioSystem(scn))."""
    system = ScenarioSystem(scn, horizon_for_depth(scn, depth), build_watch(budget, progress),
                            monitors=needs_monitors(properties))
    return bmc_system(system, properties, depth, budget, progress, solver)


def bmc_system(system: SymbolicSystem, properties: tuple[str, ...], depth: int = 20,
               budget: float | None = None, progress: Callable[[Progress], None] | None = None,
               solver: str = "incremental-bv") -> dict[str, Verdict]:
    """Check each property on all paths of exactly 0..depth transitions.

    Stops a property at its first violation.  A solver `unknown`, or the time budget running
    out, ends the remaining properties as unknown with the reason and the depth reached; an
    interrupt ends them as unknown with the reason "interrupted"."""
    if solver not in SOLVERS:
        raise PromisecheckError(f"unknown solver {solver!r}: expected one of {', '.join(SOLVERS)}")
    run = _Run(system, None, budget, list(properties))
    try:
        run.unroll = Unrolling(system, solver)
        return _unroll(run, depth, progress)
    except KeyboardInterrupt:
        return run.close_open(UNKNOWN, max(0, run.checked), INTERRUPTED)
    except ctypes.ArgumentError as exc:   # a Ctrl-C inside a z3 call's argument conversion
        if not interrupt_in_ctypes(exc):
            raise
        return run.close_open(UNKNOWN, max(0, run.checked), INTERRUPTED)
    except BudgetExhausted as exc:
        return run.close_open(UNKNOWN, run.checked, str(exc))


def _unroll(run: _Run, depth: int, progress: Callable[[Progress], None] | None
            ) -> dict[str, Verdict]:
    for k in range(depth + 1):
        if k > 0:
            run.unroll.extend()
        _check_depth(run, k)
        run.checked = k
        if progress:
            progress(Progress(k, run.elapsed(), list(run.open_)))
        if not run.open_:
            break
        if run.out_of_time() and k < depth:
            return run.close_open(UNKNOWN, k, f"time budget of {run.budget:.0f} s ran out")
    return run.close_open(HOLDS_TO_DEPTH, depth)


def _bads(run: _Run, names: list[str], kind: str, i: int) -> list[z3.BoolRef]:
    return [b for b in (run.system.bad(n, kind, i) for n in names) if b is not None]


def _check_depth(run: _Run, k: int) -> None:
    """Every open property at depth k.  One query asks whether any of them is bad (state
    claims at k, step claims on the transition into k).  While it is sat, each property whose
    claim the model violates takes its counterexample from that model (replayed like any
    other) and the rest are asked again together; an unknown answer, or a model none of
    whose violations replays, falls back to one query per property."""
    while run.open_:
        bads = _bads(run, run.open_, "state", k) + (_bads(run, run.open_, "step", k - 1)
                                                    if k else [])
        if not bads:
            return
        res = run.ask(z3.Or(bads), "any_bad")
        if res == z3.unsat:
            return
        if res == z3.sat and _from_model(run, k):
            continue
        if k > 0:
            for name in list(run.open_):
                _check(run, name, "step", k - 1)
        for name in list(run.open_):
            _check(run, name, "state", k)
        return


def _from_model(run: _Run, k: int) -> list[str]:
    """The open properties the current model violates at depth k and whose counterexample
    from it replays, each closed as violated (step claims first, as `_check` asks them)."""
    model, closed = run.unroll.model, []
    for name in list(run.open_):
        for kind, at in ((("step", k - 1),) if k else ()) + (("state", k),):
            bad = run.system.bad(name, kind, at)
            if bad is None or not z3.is_true(model.eval(bad, model_completion=True)):
                continue
            found = run.system.counterexample(model, name, kind, at)
            if not isinstance(found, str):
                run.close(name, VIOLATED, at + (1 if kind == "step" else 0), found.message, found)
                closed.append(name)
                break
    return closed


def _check(run: _Run, name: str, kind: str, at: int) -> None:
    bad = run.system.bad(name, kind, at)
    if bad is None:
        return
    res = run.ask(bad, f"bad_{name}_{kind}")
    if res == z3.unsat:
        return
    depth = at + (1 if kind == "step" else 0)
    if res == z3.unknown:
        run.close(name, UNKNOWN, max(0, depth - 1), run.why_unknown())
        return
    found = run.system.counterexample(run.unroll.model, name, kind, at)
    if isinstance(found, str):
        run.close(name, UNKNOWN, max(0, depth - 1), f"counterexample rejected: {found}")
    else:
        run.close(name, VIOLATED, depth, found.message, found)


__all__ = ["bmc", "bmc_system", "Unrolling", "SOLVERS", "Interrupted", "BudgetExhausted", "INTERRUPT_REASONS",
           "HOLDS_TO_DEPTH", "VIOLATED", "UNKNOWN", "PROVED", "Verdict", "Counterexample",
           "Progress"]
