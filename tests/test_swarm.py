"""The swarm engine (proofs/swarm.py): deep violations through a simulated prefix, replayed
end to end; never a claim that a property holds."""
from __future__ import annotations

import json

from promisecheck.cli.main import main
from promisecheck.proofs.bmc import bmc
from promisecheck.proofs.replay import expect_states, replay_steps
from promisecheck.proofs.swarm import spread, swarm
from promisecheck.proofs.verdict import HOLDS_TO_DEPTH, UNKNOWN, VIOLATED
from promisecheck.properties.claims import PROPERTIES, violation_at
from promisecheck.scenarios.catalogue import entry

K = 2


def test_violation_deeper_than_k_is_found_through_the_prefix_and_replays_end_to_end():
    scn = entry("promise-late").scenario()
    from_init = bmc(scn, ("promises_kept",), depth=K)["promises_kept"]
    assert from_init.status == HOLDS_TO_DEPTH, from_init.describe()   # BMC alone cannot reach it
    v = swarm(scn, ("promises_kept",), k=K, max_missions=4, check_missions=False)["promises_kept"]
    assert v.status == VIOLATED, v.describe()
    assert v.depth == len(v.trace.steps) > K, (v.depth, len(v.trace.steps))
    run = replay_steps(scn, v.trace.steps, expect_states(v.trace.states, "the swarm's trace"))
    assert run.mismatch is None, run.mismatch
    assert run.states == v.trace.states, "the replay from the initial state differs"
    kinds = [violation_at(scn, "promises_kept", kind, run.states, run.steps, at)
             for kind, at in (("step", len(run.steps) - 1), ("state", len(run.states) - 1))]
    assert any(kinds), kinds
    assert v.reason in kinds, (v.reason, kinds)


def test_a_mission_that_itself_violates_is_a_counterexample():
    """With k = 0 BMC judges only each start state, so a step claim (a broken promise) can be
    found only on the missions themselves: cut at the violation and replayed from the start."""
    scn = entry("promise-late").scenario()
    off = swarm(scn, ("promises_kept",), k=0, max_missions=4, check_missions=False)["promises_kept"]
    assert off.status == UNKNOWN, off.describe()
    v = swarm(scn, ("promises_kept",), k=0, max_missions=4)["promises_kept"]
    assert v.status == VIOLATED, v.describe()
    run = replay_steps(scn, v.trace.steps, expect_states(v.trace.states, "the swarm's trace"))
    assert run.mismatch is None and run.states == v.trace.states, run.mismatch
    assert violation_at(scn, "promises_kept", "step", run.states, run.steps, len(run.steps) - 1)
    assert not any(violation_at(scn, "promises_kept", "step", run.states, run.steps, i)
                   for i in range(len(run.steps) - 1)), "the trace is not cut at the first violation"


def test_a_deadlock_inside_the_bmc_suffix_is_found():
    """A state without successors is reachable before the last of the k transitions (each
    transition is assumed only up to the depth asked)."""
    scn = entry("bug-no-timeout-promiser-fails").scenario()
    v = swarm(scn, ("deadlock_freedom",), k=3, max_missions=12, check_missions=False)["deadlock_freedom"]
    assert v.status == VIOLATED, v.describe()
    run = replay_steps(scn, v.trace.steps, expect_states(v.trace.states, "the swarm's trace"))
    assert run.mismatch is None and violation_at(
        scn, "deadlock_freedom", "state", run.states, run.steps, len(run.states) - 1), run.mismatch


def test_swarm_never_claims_no_counterexample():
    scn = entry("scenario1").scenario()
    verdicts = swarm(scn, PROPERTIES, k=K, max_missions=3)
    for name, v in verdicts.items():
        assert v.status == UNKNOWN, (name, v.describe())
        assert "not exhaustive" in v.reason and "start states" in v.reason, v.reason
        assert v.depth in (-1, K), (name, v.depth)   # K only when the initial state was a start


def test_spread_covers_the_mission_and_its_end():
    import random
    got = spread(100, 8, random.Random(0))
    assert got[-1] == 100 and len(got) >= 8 and got == sorted(set(got)), got
    assert max(b - a for a, b in zip(got, got[1:])) <= 100 // 8, got


def test_cli_swarm_trace_replays(tmp_path, capsys):
    trace = tmp_path / "t.itf.json"
    code = main(["check", "promise-late", "--engine", "swarm", "--depth", str(K),
                 "--property", "promises_kept", "--missions", "4", "--trace", str(trace)])
    assert code == 1, capsys.readouterr()
    doc = json.loads(trace.read_text())
    assert len(doc["states"]) > K + 1, len(doc["states"])
    assert main(["replay", str(trace)]) == 0, capsys.readouterr().err


def test_cli_may_stall_is_recorded_and_replayed(tmp_path, capsys):
    trace = tmp_path / "t.itf.json"
    code = main(["check", "promise-late", "--engine", "swarm", "--depth", str(K),
                 "--property", "promises_kept", "--missions", "4", "--may-stall", "R2D2",
                 "--trace", str(trace)])
    assert code == 1, capsys.readouterr()
    assert json.loads(trace.read_text())["#meta"]["scenario_args"]["may_stall"] == ["R2D2"]
    assert main(["replay", str(trace)]) == 0, capsys.readouterr().err


def test_cli_swarm_options_are_refused_elsewhere_and_bad_robots_named(capsys):
    assert main(["check", "promise-late", "--missions", "3"]) == 3
    assert "--missions applies to --engine swarm or --liveness swarm only" in capsys.readouterr().err
    assert main(["check", "promise-late", "--engine", "swarm", "--may-stall", "HAL"]) == 3
    assert "--may-stall HAL: expected a robot's name" in capsys.readouterr().err


def test_missions_vary_seed_scheduler_and_failures():
    from promisecheck.proofs.swarm import missions
    plain = list(missions(6))
    assert [m.seed for m in plain] == list(range(6)), plain
    assert {m.scheduler for m in plain} == {"effects-first", "random"}, plain
    assert {m.failures for m in plain} == {"default", "heavy", "none"}, plain
    assert (plain[0].scheduler, plain[0].failures) == ("random", "default"), plain[0]


def test_start_states_that_run_out_of_time_are_reported_not_passed():
    scn = entry("promise-late").scenario()
    v = swarm(scn, ("promises_kept",), k=K, max_missions=1, start_limit=1e-6,
              check_missions=False)["promises_kept"]
    assert v.status == UNKNOWN, v.describe()
    assert "gave up after" in v.reason and "not exhaustive" in v.reason, v.reason
    assert v.depth == -1, v.depth
