"""BMC with another solver than z3 (`--solver fresh-yices`): each query goes to Yices 2 as
SMT-LIB2 text; its values are decoded and replayed like a z3 model, so verdicts and violation
depths are z3's."""
from __future__ import annotations

import pytest

from promisecheck.cli.main import main
from promisecheck.model.errors import PromisecheckError
from promisecheck.proofs.bmc import Unrolling, bmc
from promisecheck.proofs.verdict import HOLDS_TO_DEPTH, UNKNOWN, VIOLATED
from promisecheck.scenarios.catalogue import entry


@pytest.mark.parametrize("name,prop", [("bug-reject-to-formulated", "lifecycle_legal"),
                                       ("bug-promises-at-formulation", "promise_graph_acyclic")])
def test_yices_finds_the_violation_z3_finds(name, prop):
    e = entry(name)
    z = bmc(e.scenario(), (prop,), depth=e.depth)[prop]
    y = bmc(e.scenario(), (prop,), depth=e.depth, solver="fresh-yices")[prop]
    assert z.status == y.status == VIOLATED, (z.describe(), y.describe())
    assert y.depth == z.depth
    assert y.trace is not None and len(y.trace.steps) == y.depth   # replayed on the executive


def test_yices_says_holds_to_depth_where_z3_does():
    e = entry("scenario1")
    got = bmc(e.scenario(), ("resources_held_exclusively",), depth=8, solver="fresh-yices")
    assert got["resources_held_exclusively"].status == HOLDS_TO_DEPTH
    assert got["resources_held_exclusively"].depth == 8


def test_a_budget_that_runs_out_is_unknown_with_the_reason():
    e = entry("promise-late")
    got = bmc(e.scenario(), ("promises_kept",), depth=e.depth, budget=0.5, solver="fresh-yices")
    v = got["promises_kept"]
    assert v.status == UNKNOWN and "budget" in v.reason, v.describe()


def test_a_system_without_named_variables_is_refused():
    class Bare:
        def init(self):
            import z3
            return z3.BoolVal(True)
    with pytest.raises(PromisecheckError, match="names its variables"):
        Unrolling(Bare(), "fresh-yices")


def test_the_cli_takes_the_solver(capsys):
    assert main(["check", "--engine", "bmc", "bug-reject-to-formulated", "--property", "lifecycle_legal",
                 "--depth", "12", "--solver", "fresh-yices"]) == 1
    assert "violated" in capsys.readouterr().out
