"""The explicit search with times relative to now (proofs/timeshift.py,
model/abstraction.py `shifted_state`): the shift is exact where it should be, a closed set of
shifted states is proved only through the encoding's certificate, a too coarse abstraction
is refused by that certificate, violations come back as concrete replayed traces, and what
the abstraction alone says is never reported as a bounded verdict."""
from __future__ import annotations

import pytest

from promisecheck.cli.main import main
from promisecheck.model.abstraction import MAX_OLD, mapped_times, shifted_state, time_cap
from promisecheck.model.executive import initial_state, successors
from promisecheck.model.scenario import Scenario
from promisecheck.proofs.explicit import (
    EXHAUSTED,
    certify_closed,
    check_explicit,
    check_explicit_system,
    explore_system,
)
from promisecheck.proofs.timeshift import RelativeTimeSystem
from promisecheck.proofs.verdict import PROVED, UNKNOWN, VIOLATED
from promisecheck.properties.claims import PROPERTIES
from promisecheck.scenarios.catalogue import CATALOGUE, entry

LIVELOCK = "bug-lock-kept-on-failure"
"""A planted bug whose concrete states grow with the clock (a robot keeps a leaked lock, the
other keeps retrying): the absolute search never closes, the relative one does."""


def _scn(name: str) -> Scenario:
    return entry(name).scenario()


def _run(scn: Scenario, steps: int) -> list:
    """States along one deterministic run (always the last successor: time advances when it
    may, so the run gets past the window)."""
    s, out = initial_state(scn), []
    for _ in range(steps):
        nxt = successors(scn, s)
        if not nxt:
            break
        s = nxt[-1][1]
        out.append(s)
    return out


def test_shifting_a_state_in_time_does_not_change_its_shifted_form() -> None:
    scn = _scn(LIVELOCK)
    w = time_cap(scn)
    base = w + MAX_OLD + 1
    seen = 0
    for s in _run(scn, 120):
        later = mapped_times(s, lambda t: t if t == -1 else t + 1000)
        assert later.now == s.now + 1000
        assert shifted_state(later, w, base) == shifted_state(s, w, base), s
        seen += s.now > w
    assert seen, "the run never got past the window: the old-time branch was not exercised"


def test_old_times_keep_their_order_but_not_their_distance() -> None:
    scn = _scn(LIVELOCK)
    w = time_cap(scn)
    base = w + MAX_OLD + 1
    s = next(s for s in _run(scn, 400) if s.now > 3 * w)
    moved = mapped_times(s, lambda t: t if t == -1 or s.now - t <= w else t - 7)
    assert moved != s and shifted_state(moved, w, base) == shifted_state(s, w, base)
    near = mapped_times(s, lambda t: t if t != s.now else t + 1)   # one distance within the window
    assert shifted_state(near, w, base) != shifted_state(s, w, base)


def test_livelocked_entry_closes_and_is_proved_through_the_certificate() -> None:
    """The absolute search gives no proof (time grows); the relative one closes and z3
    certifies the closure over every state up to the encoding's horizon."""
    scn = _scn(LIVELOCK)
    props = ("deadlock_freedom", "promise_graph_acyclic", "timeout_soundness")
    absolute = check_explicit(scn, props, 60, budget=60)
    assert all(v.status != PROVED for v in absolute), [v.describe() for v in absolute]
    got = {v.property: v for v in check_explicit(scn, props, budget=120, time_base="relative",
                                                 depth=10_000, certify_max_states=5_000)}
    for name in ("deadlock_freedom", "promise_graph_acyclic"):
        assert got[name].status == PROVED, got[name].describe()
        assert "relative to now" in got[name].reason and "HorizonSystem" in got[name].reason
    bug = got["timeout_soundness"]          # the planted property: a concrete replayed trace
    assert bug.status == VIOLATED, bug.describe()
    assert bug.trace.states[0] == initial_state(scn) and bug.trace.states[0].now == 0
    assert bug.depth == len(bug.trace.steps)


def test_step_claims_are_judged_in_the_frame_of_the_steps_start() -> None:
    """A promise's valid-at passing between now and now′ reads both ends of the step; on the
    successor's own shifted state it would never fire (the certificate refused the proof
    that came of it, which is how this was found).  Same violation, same depth, as the
    absolute search."""
    scn = _scn("bug-no-timeout-promiser-fails")
    absolute = check_explicit(scn, ("promises_kept",), 20)[0]
    relative = check_explicit(scn, ("promises_kept",), 10_000, time_base="relative")[0]
    assert absolute.status == relative.status == VIOLATED, relative.describe()
    assert relative.depth == absolute.depth and relative.trace.steps == absolute.trace.steps


def test_a_window_too_small_is_refused_by_the_certificate() -> None:
    """The abstraction is not trusted: with 3 s instead of the scenario's cap the shifted
    states close too, but the closure is not inductive on the encoding."""
    system = RelativeTimeSystem(_scn(LIVELOCK))
    system.window = 3
    system.base = system.window + MAX_OLD + 1
    exp = explore_system(system, 10_000, budget=60)
    assert exp.status == EXHAUSTED, exp.status
    why = certify_closed(exp, ("deadlock_freedom",))["deadlock_freedom"]
    assert why is not None and "I ∧ T ⇒ I′" in why, why
    v = check_explicit_system(system, ("deadlock_freedom",), 10_000)[0]
    assert v.status == UNKNOWN and "not proved" in v.reason, v.describe()


def test_uncertified_relative_search_is_unknown_not_bounded() -> None:
    """Cut off before it closes, the relative search's "no violation" rests on the
    abstraction alone: unknown, never "no counterexample up to depth"."""
    got = check_explicit(_scn(LIVELOCK), ("deadlock_freedom",), 5, time_base="relative")[0]
    assert got.status == UNKNOWN, got.describe()
    assert "relative to now" in got.reason and "not certified" in got.reason


def test_a_counterexample_that_has_no_concrete_counterpart_is_rejected() -> None:
    system = RelativeTimeSystem(_scn("scenario1"))
    init = system.initial()
    step, nxt = system.successors(init)[0]
    wrong = mapped_times(nxt, lambda t: t if t == -1 else t + 1)   # no concrete successor is this
    assert isinstance(system.concretize([step], [init, wrong]), str)
    path = system.concretize([step], [init, nxt])
    assert not isinstance(path, str), path
    steps, states = path
    assert states[0] == initial_state(system.scn) and len(steps) == 1
    assert system.canon(states[1]) == nxt and steps[0].name == step.name


@pytest.mark.slow
@pytest.mark.parametrize("e", [e for e in CATALOGUE if e.planted in PROPERTIES],
                         ids=lambda e: e.name)
def test_relative_search_never_proves_a_planted_bug(e) -> None:
    v = check_explicit(e.scenario(), (e.planted,), 10_000, budget=120, time_base="relative",
                       certify_max_states=20_000)[0]
    assert v.status != PROVED, v.describe()


def test_cli_time_relative(capsys) -> None:
    assert main(["check", "scenario1", "--engine", "bfs", "--time", "relative",
                 "--property", "deadlock_freedom", "--property", "promises_kept"]) == 0
    out = capsys.readouterr().out
    assert out.count("proved") == 2, out
    assert main(["check", "scenario1", "--engine", "bmc", "--time", "relative"]) == 3
    assert "--time applies to --engine bfs only" in capsys.readouterr().err
    assert main(["check", "scenario1", "--engine", "bfs", "--time", "relative",
                 "--property", "waits_end"]) == 3
    assert "applies to the safety properties" in capsys.readouterr().err


@pytest.mark.slow
def test_auto_proves_what_only_the_relative_search_closes() -> None:
    """auto's bounded process: the first search cannot close the livelocked entry; the
    relative one does, and its certified proof is auto's verdict."""
    from promisecheck.proofs.portfolio import portfolio
    got = portfolio(_scn(LIVELOCK), ("deadlock_freedom",), 30, 180)["deadlock_freedom"]
    assert got.status == PROVED, got.describe()
    assert "relative to now" in got.reason and "z3 and yices" in got.reason, got.reason
