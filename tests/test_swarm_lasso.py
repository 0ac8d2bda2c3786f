"""Liveness on simulated missions (proofs/swarm_lasso.py, `--liveness swarm`): every lasso it
reports replays on the executive and is a lasso the explicit search's own test accepts, it
finds the violations the whole-graph search finds on the catalogue, and a property that holds
on the whole abstract graph is never reported violated (only unknown: sampling proves
nothing)."""
from __future__ import annotations

import json

import pytest

from promisecheck.cli.main import main
from promisecheck.proofs.lasso import check_liveness, lasso_violation
from promisecheck.proofs.replay import expect_states, replay_steps
from promisecheck.proofs.swarm import missions, simulate_mission
from promisecheck.proofs.swarm_lasso import lassos_on, swarm_liveness
from promisecheck.scenarios.catalogue import entry

LIVE = ("waits_end", "goals_finish", "no_livelock")


def _assert_a_replayed_lasso(scn, name, v) -> None:
    assert v.status == "violated" and v.trace is not None and v.trace.loop is not None, v
    again = replay_steps(scn, v.trace.steps, expect_states(v.trace.states, "the verdict"))
    assert again.mismatch is None, again.mismatch
    msg, why = lasso_violation(scn, name, again.states, again.steps, v.trace.loop)
    assert msg == v.reason, (msg, why, v.reason)


@pytest.mark.parametrize("name,props", [
    ("bug-no-timeout-promiser-fails", LIVE),               # a dead end: a stutter lasso
    ("promiser-fails-with-timeout", ("no_livelock",)),     # mutual rejection, forever
    ("xenonite-start-machine-waits", LIVE),                # the START-MACHINE wait
])
def test_the_swarm_finds_the_catalogue_lassos(name, props):
    scn = entry(name).scenario()
    got = swarm_liveness(scn, props, max_missions=300, budget=120)
    for p in props:
        _assert_a_replayed_lasso(scn, p, got[p])


def test_what_holds_on_the_whole_graph_is_never_reported_violated():
    """promiser-fails-with-timeout: waits_end and goals_finish hold on every abstract state
    (the explicit search, below); the swarm closes thousands of cycles and says unknown."""
    scn = entry("promiser-fails-with-timeout").scenario()
    whole = check_liveness(scn, ("waits_end", "goals_finish"))
    assert all(v.status == "no counterexample up to depth" for v in whole.values()), whole
    got = swarm_liveness(scn, ("waits_end", "goals_finish"), max_missions=100)
    for v in got.values():
        assert v.status == "unknown" and v.depth == 0, v
        assert "not exhaustive" in v.reason and "100 simulated missions" in v.reason, v.reason


def test_a_mission_that_completes_closes_no_stutter_lasso():
    """A run that ends the scenario is no lasso at its last state, and one that stops with
    nothing enabled is (the dependent's wait of bug-no-timeout-promiser-fails)."""
    scn = entry("bug-no-timeout-promiser-fails").scenario()
    ends = {}
    for m in missions(40):
        run = simulate_mission(scn, m, 2000, None)
        found, _, _ = lassos_on(scn, run, ["waits_end"])
        ends.setdefault(str(run.status), []).append("waits_end" in found)
    assert ends.get("completed") and not any(ends["completed"]), ends
    assert ends.get("deadlock") and all(ends["deadlock"]), ends


def test_liveness_swarm_on_the_command_line(tmp_path, capsys):
    trace = tmp_path / "l.itf.json"
    assert main(["check", "promiser-fails-with-timeout", "--property", "no_livelock",
                 "--liveness", "swarm", "--missions", "50", "--trace", str(trace)]) == 1
    assert "no_livelock" in capsys.readouterr().out
    doc = json.loads(trace.read_text())
    assert isinstance(doc["loop"], int), doc.get("loop")
    assert main(["replay", str(trace)]) == 0
    assert "the lasso closes" in capsys.readouterr().out
    assert main(["check", "scenario3", "--property", "no_livelock", "--missions", "3"]) == 3
    assert "--liveness swarm" in capsys.readouterr().err
