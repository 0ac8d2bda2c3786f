"""BMC over rounds of chained steps (proofs/chain.py): a round is a sequence of real steps,
so its counterexamples replay on the executive like plain BMC's; k rounds cover every path
of k steps, so nothing plain BMC finds within k is missed; the lanes together are the plain
transition."""
from __future__ import annotations

import pytest
import z3

from promisecheck.encodings.layout import decode_state, model_values
from promisecheck.model.errors import PromisecheckError
from promisecheck.model.executive import initial_state
from promisecheck.proofs.bmc import bmc
from promisecheck.proofs.chain import ChainedSystem, chained_bmc, default_round
from promisecheck.proofs.replay import expect_states, replay_steps
from promisecheck.proofs.system import ScenarioSystem
from promisecheck.proofs.verdict import HOLDS_TO_DEPTH, VIOLATED
from promisecheck.scenarios.catalogue import entry


@pytest.mark.parametrize("name,prop", [("mutual-rejection", "promise_graph_acyclic"),
                                       ("bug-take-delayed-resource", "resources_held_exclusively"),
                                       ("promise-late", "promises_kept")])
def test_rounds_find_what_plain_bmc_finds_and_the_trace_replays(name, prop) -> None:
    scn = entry(name).scenario()
    plain = bmc(scn, (prop,), depth=entry(name).depth)[prop]
    assert plain.status == VIOLATED, plain.describe()
    got = chained_bmc(scn, (prop,), depth=plain.depth)[prop]
    assert got.status == VIOLATED, got.describe()
    assert got.depth <= plain.depth                     # k rounds hold every path of k steps
    assert got.trace.states[0] == initial_state(scn)   # replayed from the start by the executive
    assert len(got.trace.steps) >= got.depth


def test_no_counterexample_says_what_its_rounds_cover() -> None:
    scn = entry("scenario1").scenario()
    v = chained_bmc(scn, ("deadlock_freedom",), depth=3)["deadlock_freedom"]
    assert v.status == HOLDS_TO_DEPTH and v.depth == 3, v.describe()
    assert "depth counts rounds of" in v.reason and "every path of up to 3 steps" in v.reason


def test_the_lanes_together_are_the_plain_transition() -> None:
    """T(0) ⇔ the disjunction of the lane transitions, asked of z3 both ways."""
    scn = entry("scenario3").scenario()
    enc = ScenarioSystem(scn).enc
    lanes = z3.Or([enc.lane_transition(0, x) for x in default_round(len(scn.agents))])
    for query in (z3.And(enc.transition(0), z3.Not(lanes)), z3.And(lanes, z3.Not(enc.transition(0)))):
        s = z3.SolverFor("QF_BV")
        s.add(query)
        assert s.check() == z3.unsat


def test_rounds_decode_to_steps_the_executive_replays() -> None:
    """A model of two rounds with at least four sub-steps taken (both robots of
    mutual-rejection act from the start), decoded sub-step by sub-step, replays state for
    state."""
    scn = entry("mutual-rejection").scenario()
    system = ChainedSystem(ScenarioSystem(scn), default_round(len(scn.agents)))
    subs = [system.idle(t) for t in range(2 * system.m)]
    s = z3.SolverFor("QF_BV")
    s.add(system.init(), system.trans(0), system.trans(1),
          z3.PbGe([(z3.Not(x), 1) for x in subs], 4))
    assert s.check() == z3.sat
    model, enc = s.model(), system.enc
    taken = system.taken(model, 2 * system.m)
    assert len(taken) >= 4, taken
    steps = [enc.decode_step(model, t) for t in taken]
    states = [decode_state(enc.lay, model_values(enc.sv(t), model))
              for t in [0] + [t + 1 for t in taken]]
    run = replay_steps(scn, steps, expect_states(states, "the decoded state"))
    assert run.mismatch is None and len(run.steps) == len(taken), run.mismatch


def test_a_round_needs_one_system_lane() -> None:
    base = ScenarioSystem(entry("scenario1").scenario())
    with pytest.raises(PromisecheckError, match="exactly one system lane"):
        ChainedSystem(base, (0, 1))
    with pytest.raises(PromisecheckError, match="no agent 7"):
        ChainedSystem(base, (7, None))
