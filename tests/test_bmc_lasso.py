"""Liveness by BMC for lassos (proofs/bmc_lasso.py), against the explicit search over the whole
abstract graph (proofs/lasso.py) on scenarios small enough for both."""
from __future__ import annotations

import pytest
import z3
from hypothesis import HealthCheck, given, settings

from promisecheck.cli.main import main
from promisecheck.model import scenario as sc
from promisecheck.model.scenario import compile_scenario
from promisecheck.proofs.bmc_lasso import check_liveness_bmc
from promisecheck.proofs.lasso import check_liveness, lasso_violation
from promisecheck.proofs.verdict import HOLDS_TO_DEPTH, VIOLATED
from promisecheck.testing.strategies import scenarios

LIVE = ("goals_finish", "waits_end", "no_livelock")


def waiting_robot(timeout: int | None, maintain: bool = False) -> sc.Scenario:
    """R1's one goal G1 runs `act1`, whose start condition (q) nothing ever makes true; the
    mission ends when (q) holds, so never.

    Expected before running: without a pending timeout act1 waits forever and no event is
    due, so from the dispatched goal no step at all is possible: a lasso of no steps, violating
    waits_end and goals_finish (the goal stays DISPATCHED); no_livelock holds, since a team
    that does nothing is not busy.  With a timeout of 2 s, act1 times out, G1 fails, and every
    wait ends: waits_end and goals_finish hold, and so does no_livelock — each round fails a
    goal."""
    act = sc.ActionSpec("act1", (), (sc.ConditionSpec("start", "(q)"),), (), (1, 1))
    preds = (sc.PredicateSpec("q", ()), sc.PredicateSpec("may-g1", ("robot",)))
    goal = sc.GoalClassSpec("G1", "G1", (("?r", "robot"),), "(may-g1 ?r)", None, 0, (), (),
                            (sc.PlanSpec((("act1", ()),)),))
    spec = sc.ScenarioSpec("waiting-robot", {"robot": ("R1",)}, preds, (act,), (goal,),
                           (sc.AgentSpec("R1", "R1"),), (), (("may-g1", ("R1",)),), "(q)",
                           sc.Options(pending_timeout=timeout), horizon=40)
    return compile_scenario(spec)


@pytest.fixture(scope="module")
def no_timeout():
    scn = waiting_robot(None)
    return scn, check_liveness(scn, LIVE), check_liveness_bmc(scn, LIVE, depth=8)


def test_without_a_timeout_bmc_finds_the_waits_the_explicit_search_finds(no_timeout):
    scn, explicit, symbolic = no_timeout
    want = {p: str(v.status) for p, v in explicit.items()}
    assert want == {"goals_finish": "violated", "waits_end": "violated",
                    "no_livelock": "no counterexample up to depth"}, want
    got = {p: str(v.status) for p, v in symbolic.items()}
    assert got == want, {p: v.describe() for p, v in symbolic.items()}


def test_a_bmc_lasso_replays_and_closes(no_timeout):
    scn, _, symbolic = no_timeout
    v = symbolic["waits_end"]
    cex = v.trace
    assert cex is not None and cex.loop is not None and 0 <= cex.loop < len(cex.states)
    msg, why = lasso_violation(scn, "waits_end", cex.states, cex.steps, cex.loop)
    assert msg is not None, why
    assert "act1" in v.reason and "waits forever" in v.reason


def test_an_idle_stutter_is_no_livelock(no_timeout):
    """The stutter of waits_end is not a livelock: nobody keeps trying (the replay check
    said otherwise before; found by this engine)."""
    scn, _, symbolic = no_timeout
    cex = symbolic["waits_end"].trace
    msg, why = lasso_violation(scn, "no_livelock", cex.states, cex.steps, cex.loop)
    assert msg is None and "idle" in why, (msg, why)


def test_with_a_timeout_no_lasso_up_to_the_depth():
    scn = waiting_robot(2)
    symbolic = check_liveness_bmc(scn, LIVE, depth=10)
    explicit = check_liveness(scn, LIVE)
    assert {p: v.status for p, v in symbolic.items()} == {p: HOLDS_TO_DEPTH for p in LIVE}
    assert {p: v.status for p, v in explicit.items()} == {p: HOLDS_TO_DEPTH for p in LIVE}
    assert all(v.depth == 10 for v in symbolic.values())


def blocked_rounds() -> sc.Scenario:
    """waiting_robot without a timeout, with M1: R1's G1 holds the mutex M1 while act1 waits
    forever, and R2's G2 needs M1 too.

    Expected before running: R2 formulates G2, asks for M1, is rejected, releases, retracts,
    waits out the MAINTAIN wait and formulates again, round after round; no goal completes or
    fails, so no_livelock is violated by a cycle of several steps (fair: R1 has nothing
    enabled, R2 and time move), and waits_end by R1's act1."""
    act = sc.ActionSpec("act1", (), (sc.ConditionSpec("start", "(q)"),), (), (1, 1))
    preds = (sc.PredicateSpec("q", ()), sc.PredicateSpec("may-g1", ("robot",)),
             sc.PredicateSpec("may-g2", ("robot",)))
    goals = tuple(sc.GoalClassSpec(g, g, (("?r", "robot"),), f"(may-{g.lower()} ?r)", None, 0,
                                   ("M1",), (), (sc.PlanSpec((("act1", ()),)),))
                  for g in ("G1", "G2"))
    spec = sc.ScenarioSpec("blocked-rounds", {"robot": ("R1", "R2")}, preds, (act,), goals,
                           (sc.AgentSpec("R1", "R1"), sc.AgentSpec("R2", "R2")), (),
                           (("may-g1", ("R1",)), ("may-g2", ("R2",))), "(q)",
                           sc.Options(promise_resources=False), horizon=60)
    return compile_scenario(spec)


@pytest.mark.slow   # about 90 s: the lasso is 18 steps
def test_a_lasso_whose_cycle_has_steps():
    scn = blocked_rounds()
    explicit = check_liveness(scn, ("no_livelock",))["no_livelock"]
    assert explicit.status == VIOLATED, explicit.describe()
    v = check_liveness_bmc(scn, ("no_livelock",), depth=explicit.depth + 4)["no_livelock"]
    assert v.status == VIOLATED, v.describe()
    cycle = v.trace.steps[v.trace.loop:]
    assert len(cycle) >= 3 and {"formulate_goals", "advance_time"} <= {st.name for st in cycle}
    msg, why = lasso_violation(scn, "no_livelock", v.trace.states, v.trace.steps, v.trace.loop)
    assert msg is not None, why


def test_the_cli_takes_the_bmc_liveness_engine(capsys):
    assert main(["check", "scenario1", "--property", "waits_end", "--liveness", "bmc",
                 "--depth", "3"]) == 0
    assert "no counterexample up to depth 3" in capsys.readouterr().out


@settings(max_examples=6, deadline=None, suppress_health_check=list(HealthCheck))
@given(scn=scenarios(max_goal_classes=2, max_agents=2))
def test_a_bmc_lasso_is_one_the_explicit_search_also_finds(scn):
    """Soundness against the other engine on random scenarios: each lasso BMC reports was
    replayed, so where the explicit search covered the whole abstract graph it must report
    the property violated too."""
    explicit = check_liveness(scn, LIVE, max_states=3000)
    symbolic = check_liveness_bmc(scn, LIVE, depth=4)
    for p in LIVE:
        if symbolic[p].status == VIOLATED and "states explored" in explicit[p].reason:
            assert explicit[p].status == VIOLATED, (p, symbolic[p].describe(), explicit[p].describe())


def test_every_time_variable_of_the_layout_is_compared_relative_to_now():
    """A new time variable left out of TIME_VARS would be compared exactly (lassos through
    it missed); the layout's variables of the time width are now, references, or listed."""
    from promisecheck.encodings.transition import Encoding
    from promisecheck.proofs.bmc_lasso import TIME_VARS
    from promisecheck.scenarios.catalogue import entry
    enc = Encoding(entry("bug-take-delayed-resource").scenario())
    width = enc.lay.w.time
    assert all(v.size() != width for v in (enc.sv(0).gslot + enc.sv(0).phase)), "widths coincide"
    times = {n for n, v in enc.sv(0).all_vars().items() if not z3.is_bool(v) and v.size() == width}
    unlisted = {n for n in times if n != "now" and not n.startswith(TIME_VARS + ("from_fat",
                                                                                 "orph_fat"))}
    assert unlisted == set(), unlisted


def test_liveness_bmc_without_a_liveness_property_is_refused(capsys):
    assert main(["check", "scenario1", "--liveness", "bmc", "--depth", "2"]) == 3
    assert "--liveness applies to the liveness properties only" in capsys.readouterr().err
