"""The solver portfolio (proofs/solvers.py): another solver's model decodes and replays
like z3's; the SMT-LIB2 answer parser."""
from __future__ import annotations

import pytest

from promisecheck.encodings.layout import horizon_for_depth
from promisecheck.proofs.bmc import bmc
from promisecheck.proofs.solvers import (
    ValueModel,
    bmc_query,
    literal_value,
    parse_values,
    sexprs,
    solve,
)
from promisecheck.proofs.system import ScenarioSystem
from promisecheck.proofs.verdict import VIOLATED, Counterexample
from promisecheck.scenarios.catalogue import entry

pytestmark = pytest.mark.slow   # 3 minutes: Xenonite queries to three solvers


@pytest.fixture(scope="module")
def late():
    """promise-late's system at its violation depth (found by z3's BMC)."""
    scn = entry("promise-late").scenario()
    want = bmc(scn, ("promises_kept",), depth=entry("promise-late").depth)["promises_kept"]
    assert want.status == VIOLATED, want.describe()
    return ScenarioSystem(scn, horizon_for_depth(scn, want.depth)), want.depth


def _found(system, who: str, prop: str, k: int) -> tuple[str, int, str]:
    """The first claim kind whose query at depth k is sat for `who`, replayed."""
    for kind, at in (("state", k), ("step", k - 1)):
        assertions, wanted = bmc_query(system, [prop], k, kinds=(kind,))
        ans = solve(who, assertions, wanted, timeout=120)
        if ans.result == "sat":
            cex = system.counterexample(ValueModel(wanted, ans.values), prop, kind, at)
            assert isinstance(cex, Counterexample), (who, cex)
            return kind, len(cex.steps), cex.property
        assert ans.result == "unsat", (who, ans)
    raise AssertionError(f"{who}: no sat query at depth {k}")


@pytest.mark.parametrize("solver", ["yices", "bitwuzla"])
def test_another_solvers_model_replays_to_the_same_verdict_as_z3s(late, solver):
    if solver == "bitwuzla":
        pytest.importorskip("bitwuzla")
    system, k = late
    want = _found(system, "z3", "promises_kept", k)
    assert want[1] == k, want
    assert _found(system, solver, "promises_kept", k) == want, solver


def test_a_wrong_value_is_rejected_by_the_replay(late):
    """The replay is what makes another solver's model a counterexample: one wrong value
    (the first selector's kind) and it no longer confirms."""
    system, k = late
    assertions, wanted = bmc_query(system, ["promises_kept"], k, kinds=("step",))
    ans = solve("yices", assertions, wanted, timeout=120)
    assert ans.result == "sat", ans
    kind0 = str(system.step_vars(0)[0])
    ans.values[kind0] = (ans.values[kind0] + 1) % 16
    got = system.counterexample(ValueModel(wanted, ans.values), "promises_kept", "step", k - 1)
    assert isinstance(got, str), got


def test_an_unsat_query_is_unsat_for_every_solver():
    scn = entry("promise-late").scenario()
    system = ScenarioSystem(scn, horizon_for_depth(scn, 2))
    assertions, wanted = bmc_query(system, ["promises_kept"], 2)
    for who in ("z3", "yices"):
        assert solve(who, assertions, wanted).result == "unsat", who


def test_get_value_answers_parse():
    answer = sexprs("sat\n((|now@0| #b0101) (ended@0 false) (|x y| (_ bv7 4)) (z #x1f))")
    assert answer[0] == "sat"
    assert parse_values(answer[1]) == {"now@0": 5, "ended@0": False, "x y": 7, "z": 31}
    with pytest.raises(ValueError):
        literal_value("5")
    with pytest.raises(ValueError):
        sexprs("((a b)")
