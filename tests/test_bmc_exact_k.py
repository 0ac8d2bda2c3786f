"""Depth k means exactly k transitions (STYLE.md "Exactly k"): a system that deadlocks in its
initial state is caught at depth 0, and a deadlock first reachable in k transitions is found
at depth k and not at depth k - 1."""
from __future__ import annotations

from dataclasses import replace

from promisecheck.model.scenario import compile_scenario
from promisecheck.proofs.bmc import bmc
from promisecheck.proofs.verdict import HOLDS_TO_DEPTH, VIOLATED
from promisecheck.scenarios.catalogue import Mini, mini_spec


def test_deadlock_at_depth_zero_is_found_at_depth_zero() -> None:
    scn = compile_scenario(mini_spec("stuck0", Mini(starters=(), cleaners=())))
    v = bmc(scn, ("deadlock_freedom",), 0)["deadlock_freedom"]
    assert v.status == VIOLATED and v.depth == 0, v.describe()
    assert v.trace.steps == [], v.trace.steps


def test_deadlock_after_k_steps_needs_exactly_depth_k() -> None:
    """One robot starts the machine, nobody can clean it, the end condition never holds."""
    spec = mini_spec("stuck-k", Mini(robots=("WALL-E",), starters=("WALL-E",), cleaners=()))
    scn = compile_scenario(replace(spec, end_condition="(machine-in-state M1 IDLE)"))
    at0 = bmc(scn, ("deadlock_freedom",), 0)["deadlock_freedom"]
    assert at0.status == HOLDS_TO_DEPTH and at0.depth == 0, at0.describe()
    found = bmc(scn, ("deadlock_freedom",), 12)["deadlock_freedom"]
    assert found.status == VIOLATED, found.describe()
    k = found.depth
    assert k >= 1 and len(found.trace.steps) == k, (len(found.trace.steps), k)
    below = bmc(scn, ("deadlock_freedom",), k - 1)["deadlock_freedom"]
    assert below.status == HOLDS_TO_DEPTH and below.depth == k - 1, (k, below.describe())
