"""The cross-checks under every configuration switch, each value pinned in turn.

The random scenarios of testing/strategies.py draw every switch at random, so a switch value
could go unexercised by chance.  Here each value of each switch (semantics cx/paper, promises
on/off, promise replication on/off, PROMISE-r resources on/off, pending timeouts on/off, per-
mutex/atomic locks, promise expiry by the promiser/for everyone) is fixed while the rest of
the scenario is random, and three cross-checks run on it: one-step agreement along a random
walk, a simulated run as a path of the encoding, and BMC against breadth-first search on the
executive (tests/test_random_scenarios.py has the checks).  Xenonite Apr-2022 gets the one-step agreement
and trace inclusion along a simulated run; Dec-2021 is outside the encoding (its machine timer),
which refuses it with an error."""
from __future__ import annotations

from dataclasses import replace

import pytest
from hypothesis import given
from hypothesis import strategies as st
from test_random_scenarios import (
    SMALL,
    _agree_at,
    _bmc_matches_the_executive,
    _first_foreign_step,
    _one_step_agreement,
    _run_is_a_path,
    examples,
)

from promisecheck.encodings.layout import Unsupported
from promisecheck.encodings.transition import Encoding
from promisecheck.model.scenario import Options
from promisecheck.model.simulate import simulate
from promisecheck.scenarios.xenonite import xenonite
from promisecheck.testing.strategies import Reached, options, reachable_states, scenarios

SWITCHES: dict[str, tuple[object, ...]] = {
    "semantics": ("cx", "paper"),
    "use_promises": (True, False),
    "replicate_promises": (True, False),
    "promise_resources": (True, False),
    "pending_timeout": (None, 3),
    "locks": ("per-mutex", "atomic"),
    "promise_expiry": ("by-promiser", "global"),
    "latency": (0, 1),
    "til_planning": (False, True),   # plans broken by a promise's TIL fail planning
}
CASES = [(name, value) for name, values in SWITCHES.items() for value in values]


HANDOVER_NEEDS = {"use_promises": True, "replicate_promises": True, "promise_resources": True}
"""The handover scenarios switch these on (testing/strategies.scenario_specs)."""


def pinned(name: str, value: object) -> st.SearchStrategy:
    """Random scenarios with one option fixed: plain ones, and ones built for the handover
    where the value allows it."""
    opts = options().map(lambda o: replace(o, **{name: value}))
    plain = scenarios(option_strategy=opts, **SMALL)
    if HANDOVER_NEEDS.get(name, value) != value:
        return plain
    return st.one_of(plain, scenarios(option_strategy=opts, handover=True, **SMALL))


def test_every_option_field_that_is_a_switch_is_listed():
    """A new two-valued option must be added here (or it is not cross-checked pinned)."""
    fields = set(vars(Options()))
    assert set(SWITCHES) <= fields, set(SWITCHES) - fields
    for name, values in SWITCHES.items():
        assert len(set(values)) == 2, name


def _cross_checks(name: str, value: object, n: int, depths: range) -> None:
    @examples(n)
    @given(data=st.data(), seed=st.integers(0, 10_000), depth=st.sampled_from(depths))
    def check(data: st.DataObject, seed: int, depth: int) -> None:
        scn = data.draw(pinned(name, value), label="scenario")
        assert getattr(scn.options, name) == value
        reached: Reached = data.draw(reachable_states(scn, max_steps=12), label="walk")
        _one_step_agreement(reached)
        _run_is_a_path(scn, seed, 15)
        _bmc_matches_the_executive(scn, depth, seed)
    check()


@pytest.mark.parametrize("name,value", CASES, ids=[f"{n}={v}" for n, v in CASES])
def test_cross_checks_with_one_switch_pinned(name: str, value: object) -> None:
    _cross_checks(name, value, 2, range(3, 5))


@pytest.mark.slow
@pytest.mark.parametrize("name,value", CASES, ids=[f"{n}={v}" for n, v in CASES])
def test_cross_checks_with_one_switch_pinned_more(name: str, value: object) -> None:
    _cross_checks(name, value, 6, range(3, 7))


def test_xenonite_dec2021_is_refused_by_the_encoding_not_checked_wrongly() -> None:
    """Dec-2021's machine timer (a delayed effect) is outside the encoding: building it is an
    error that says so, and Dec-2021 is simulated, not model-checked."""
    with pytest.raises(Unsupported, match="delayed .timer. effects"):
        Encoding(xenonite("dec2021", robots=1, containers=1))


def test_xenonite_apr2022_agrees_along_a_run() -> None:
    configuration = "apr2022"
    scn = xenonite(configuration, robots=1, containers=1)
    run = simulate(scn, 0, max_steps=25, scheduler="random")
    enc = Encoding(scn)
    for i, s in enumerate(run.states):
        _agree_at(enc, s, f"{configuration}: state {i} of a simulated run")
    assert _first_foreign_step(enc, run) is None
