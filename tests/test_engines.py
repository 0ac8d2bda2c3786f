"""Both engines on tiny hand-written transition systems (proofs/system.py), not the executive:
a deadlock at depth 0, a deadlock at exactly depth 1, a safe finite system, a step claim
violated at depth 2, a counterexample the reference side rejects, and interrupts.  Each
asserts the verdict, its depth and the trace's length; the planted engines below show the
exact-k tests fail on an unrolling of one transition too many."""
from __future__ import annotations

import os
import signal
import threading
from dataclasses import dataclass
from typing import Sequence

import pytest
import z3

from promisecheck.proofs.bmc import bmc_system
from promisecheck.proofs.explicit import check_explicit_system
from promisecheck.proofs.verdict import (
    HOLDS_TO_DEPTH,
    INTERRUPTED,
    PROVED,
    UNKNOWN,
    VIOLATED,
    Counterexample,
    Status,
    Verdict,
)

PROPS = ("deadlock_freedom", "no_bad_edge")


@dataclass
class Tiny:
    """States are small ints, a step is the edge (u, v).  deadlock_freedom: a state with no
    outgoing edge (a state claim); no_bad_edge: no step along an edge of `bad_edges` (a step
    claim).  Symbolic side: one 4-bit variable per state; explicit side: the edge list."""
    init_state: int
    edges: tuple[tuple[int, int], ...]
    bad_edges: tuple[tuple[int, int], ...] = ()
    hard: z3.BoolRef | None = None       # conjoined to every bad term from depth 1 (interrupts)

    # symbolic
    def state_vars(self, i: int) -> z3.BitVecRef:
        return z3.BitVec(f"x{i}", 4)

    def init(self) -> z3.BoolRef:
        return self.state_vars(0) == self.init_state

    def _edge(self, i: int, e: tuple[int, int]) -> z3.BoolRef:
        return z3.And(self.state_vars(i) == e[0], self.state_vars(i + 1) == e[1])

    def trans(self, i: int) -> z3.BoolRef:
        return z3.Or([self._edge(i, e) for e in self.edges] or [z3.BoolVal(False)])

    def bad(self, name: str, kind: str, i: int) -> z3.BoolRef | None:
        if (name, kind) == ("deadlock_freedom", "state"):
            enabled = z3.Or([self.state_vars(i) == u for u, _ in self.edges] or [z3.BoolVal(False)])
            term = z3.Not(enabled)
        elif (name, kind) == ("no_bad_edge", "step"):
            term = z3.Or([self._edge(i, e) for e in self.bad_edges] or [z3.BoolVal(False)])
        else:
            return None
        return z3.And(term, self.hard) if self.hard is not None and i > 0 else term

    def state_is(self, i: int, s: int) -> z3.BoolRef:
        return self.state_vars(i) == s

    def counterexample(self, model: z3.ModelRef, name: str, kind: str, i: int
                       ) -> Counterexample | str:
        n = i + 1 if kind == "step" else i
        states = [model.eval(self.state_vars(t), model_completion=True).as_long() for t in range(n + 1)]
        return self.confirm(name, kind, list(zip(states, states[1:])), states)

    # explicit
    def initial(self) -> int:
        return self.init_state

    def successors(self, s: int) -> list[tuple[tuple[int, int], int]]:
        return [((u, v), v) for u, v in self.edges if u == s]

    def violation(self, name: str, kind: str, states: Sequence[int], steps: Sequence[tuple],
                  i: int) -> str | None:
        if (name, kind) == ("deadlock_freedom", "state") and all(u != states[i] for u, _ in self.edges):
            return f"deadlock in {states[i]}"
        if (name, kind) == ("no_bad_edge", "step") and i < len(steps) and steps[i] in self.bad_edges:
            return f"bad edge {steps[i]}"
        return None

    def confirm(self, name: str, kind: str, steps: Sequence[tuple], states: Sequence[int]
                ) -> Counterexample | str:
        """The reference side: each step an edge from the state before it, from init."""
        s = self.init_state
        if states[0] != s:
            return f"state 0 is {states[0]}, not {s}"
        for i, (u, v) in enumerate(steps):
            if (u, v) not in self.edges or u != s or states[i + 1] != v:
                return f"step {i} {(u, v)} is not an edge from {s}"
            s = v
        at = len(steps) - 1 if kind == "step" else len(states) - 1
        msg = self.violation(name, kind, states, steps, at)
        return Counterexample(name, list(steps), list(states), msg) if msg else "no violation"


def _bmc(system, depth: int) -> dict[str, Verdict]:
    return bmc_system(system, PROPS, depth)


def _bfs(system, depth: int) -> dict[str, Verdict]:
    return {v.property: v for v in check_explicit_system(system, PROPS, depth)}


ENGINES = {"bmc": _bmc, "bfs": _bfs}


def _verdict(engine: str, system, depth: int, name: str) -> tuple[Status, int, int | None]:
    v = ENGINES[engine](system, depth)[name]
    if v.trace is not None:
        assert len(v.trace.states) == len(v.trace.steps) + 1, v.trace
    return v.status, v.depth, None if v.trace is None else len(v.trace.steps)


DEADLOCK_AT_0 = Tiny(0, ())
DEADLOCK_AT_1 = Tiny(0, ((0, 1),))
SAFE_CYCLE = Tiny(0, ((0, 1), (1, 2), (2, 0)), bad_edges=((5, 6),))
BAD_STEP_AT_2 = Tiny(0, ((0, 1), (1, 2), (2, 3), (3, 3)), bad_edges=((1, 2),))


@pytest.mark.parametrize("engine", ENGINES)
def test_deadlock_at_depth_0(engine: str) -> None:
    for depth in (0, 3):
        got = _verdict(engine, DEADLOCK_AT_0, depth, "deadlock_freedom")
        assert got == (VIOLATED, 0, 0), (engine, depth, got)


@pytest.mark.parametrize("engine", ENGINES)
def test_deadlock_at_exactly_depth_1(engine: str) -> None:
    got0 = _verdict(engine, DEADLOCK_AT_1, 0, "deadlock_freedom")
    assert got0 == (HOLDS_TO_DEPTH, 0, None), (engine, got0)
    for depth in (1, 4):
        got = _verdict(engine, DEADLOCK_AT_1, depth, "deadlock_freedom")
        assert got == (VIOLATED, 1, 1), (engine, depth, got)


@pytest.mark.parametrize("engine", ENGINES)
def test_safe_finite_system(engine: str) -> None:
    want = PROVED if engine == "bfs" else HOLDS_TO_DEPTH
    for name in PROPS:
        got = _verdict(engine, SAFE_CYCLE, 6, name)
        assert got == (want, 6, None), (engine, name, got)


@pytest.mark.parametrize("engine", ENGINES)
def test_step_claim_violated_at_depth_2(engine: str) -> None:
    assert _verdict(engine, BAD_STEP_AT_2, 1, "no_bad_edge") == (HOLDS_TO_DEPTH, 1, None), engine
    got = _verdict(engine, BAD_STEP_AT_2, 5, "no_bad_edge")
    assert got == (VIOLATED, 2, 2), (engine, got)
    v = ENGINES[engine](BAD_STEP_AT_2, 5)["no_bad_edge"]
    assert v.trace.steps == [(0, 1), (1, 2)] and v.trace.states == [0, 1, 2], v.trace


class OneTooMany(Tiny):
    """Planted bug: every transition also requires a successor of its target, as an unrolling
    of k + 1 transitions for depth k would."""

    def trans(self, i: int) -> z3.BoolRef:
        return z3.And(Tiny.trans(self, i), Tiny.trans(self, i + 1))

    def init(self) -> z3.BoolRef:
        return z3.And(Tiny.init(self), Tiny.trans(self, 0))


def test_one_transition_too_many_is_caught() -> None:
    """The exact-k tests fail on the planted unrolling: it hides both deadlocks."""
    for system, depth in ((OneTooMany(0, ()), 0), (OneTooMany(0, ((0, 1),)), 1)):
        v = _bmc(system, depth)["deadlock_freedom"]
        assert v.status != VIOLATED, (system, v.describe())


class Unconfirmed(Tiny):
    """The symbolic side has an edge 0 → 2 the reference side does not."""

    def trans(self, i: int) -> z3.BoolRef:
        return z3.Or(Tiny.trans(self, i), self._edge(i, (0, 2)))


def test_a_counterexample_the_reference_rejects_is_unknown_not_violated() -> None:
    v = _bmc(Unconfirmed(0, ((0, 1), (1, 0))), 3)["deadlock_freedom"]
    assert v.status == UNKNOWN and "counterexample rejected" in v.reason, v.describe()
    assert v.trace is None and v.depth == 0, v.describe()


class InterruptedAt(Tiny):
    """Raises KeyboardInterrupt while building the bad terms of depth `at` (Python code)."""
    at: int = 2

    def bad(self, name: str, kind: str, i: int) -> z3.BoolRef | None:
        if i >= self.at:
            raise KeyboardInterrupt
        return Tiny.bad(self, name, kind, i)


def test_keyboard_interrupt_in_python_ends_bmc_as_interrupted() -> None:
    got = _bmc(InterruptedAt(0, ((0, 1), (1, 2), (2, 2)), bad_edges=((0, 1),)), 10)
    assert got["no_bad_edge"].status == VIOLATED and got["no_bad_edge"].depth == 1, got
    v = got["deadlock_freedom"]
    assert (v.status, v.reason, v.depth) == (UNKNOWN, INTERRUPTED, 1), v.describe()


def _factoring() -> z3.BoolRef:
    """A query z3 needs far more than a second for: a 128-bit semiprime-like product."""
    x, y, z = (z3.BitVec(n, 128) for n in "xyz")
    return z3.And(x * y * z == 0x123456789ABCDEF1123456789ABCDEF1, z3.UGT(x, 1), z3.UGT(y, 1),
                  z3.UGT(z, 1), z3.ULT(x, 2**60), z3.ULT(y, 2**60), z3.ULT(z, 2**60))


def test_sigint_inside_z3_ends_bmc_and_its_answer_is_not_used() -> None:
    """z3 takes the SIGINT and answers `unknown`; that ends the run as interrupted.  The
    deadlock at depth 1 is guarded by a hard query, so the interrupt lands in depth 1."""
    system = Tiny(0, ((0, 1),), hard=_factoring())
    timer = threading.Timer(0.5, os.kill, (os.getpid(), signal.SIGINT))
    timer.start()
    try:
        got = _bmc(system, 10)
    finally:
        timer.cancel()
    for name in PROPS:
        v = got[name]
        assert (v.status, v.reason, v.depth) == (UNKNOWN, INTERRUPTED, 0), v.describe()


def test_status_is_a_str_enum_with_the_printed_words() -> None:
    assert [str(s) for s in Status] == ["proved", "no counterexample up to depth", "violated",
                                        "unknown"], list(Status)
    assert HOLDS_TO_DEPTH == "no counterexample up to depth" and f"{UNKNOWN}" == "unknown"


class StopsAt(Tiny):
    """Raises KeyboardInterrupt when BFS asks for the successors of state `at`."""
    at: int = 2

    def successors(self, s: int) -> list[tuple[tuple[int, int], int]]:
        if s == self.at:
            raise KeyboardInterrupt
        return Tiny.successors(self, s)


def test_keyboard_interrupt_ends_bfs_as_interrupted_and_keeps_what_it_found() -> None:
    got = _bfs(StopsAt(0, ((0, 1), (1, 2), (2, 2)), bad_edges=((0, 1),)), 10)
    assert got["no_bad_edge"].status == VIOLATED and got["no_bad_edge"].depth == 1, got
    v = got["deadlock_freedom"]
    assert v.status == UNKNOWN and INTERRUPTED in v.reason and v.depth == 2, v.describe()


class CertifyInterrupted(Tiny):
    """Raises KeyboardInterrupt while BFS builds the certificate of "proved"."""

    def state_is(self, i: int, s: int) -> z3.BoolRef:
        raise KeyboardInterrupt


def test_keyboard_interrupt_while_certifying_is_unknown_not_proved() -> None:
    got = _bfs(CertifyInterrupted(0, SAFE_CYCLE.edges, bad_edges=((5, 6),)), 6)
    for name in PROPS:
        v = got[name]
        assert v.status == UNKNOWN and INTERRUPTED in v.reason, v.describe()
