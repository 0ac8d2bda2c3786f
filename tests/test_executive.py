"""The reference executive: the paper's Scenarios 1-4, Xenonite, guards, and the CLI."""
from __future__ import annotations

import json
import subprocess
import sys

import pytest

from promisecheck.model.errors import IllegalStep, InputError
from promisecheck.model.executive import apply_step, initial_state
from promisecheck.model.simulate import goal_intervals, simulate
from promisecheck.model.state import Step
from promisecheck.scenarios.catalogue import entry
from promisecheck.scenarios.xenonite import xenonite


def _families(run, agent):
    return [(iv.family, iv.outcome, iv.promise_based) for iv in goal_intervals(run) if iv.agent == agent]


def test_scenario1_start_then_clean() -> None:
    run = simulate(entry("scenario1").scenario(), 0)
    assert run.status == "completed", run.status
    ivs = [iv for iv in goal_intervals(run) if iv.dispatched is not None]
    fams = [iv.family for iv in sorted(ivs, key=lambda iv: iv.dispatched)]
    assert fams == ["START-MACHINE", "CLEAN-MACHINE"], fams   # the mission ends with the collect
    assert ivs[0].finished <= ivs[1].dispatched, ivs


def test_scenario2_one_start_is_rejected() -> None:
    outcomes = set()
    for seed in range(6):
        run = simulate(entry("scenario2").scenario(), seed)
        assert run.status == "completed", run.status
        starts = [iv for iv in goal_intervals(run) if iv.family == "START-MACHINE"]
        outcomes |= {iv.outcome for iv in starts}
        assert sum(iv.outcome == "COMPLETED" for iv in starts) == 1, starts
    assert "REJECTED" in outcomes, outcomes


def test_scenario3_clean_formulated_from_promise_waits_in_pending_action() -> None:
    run = simulate(entry("scenario3").scenario(), 0)
    assert run.status == "completed", run.status
    clean = [iv for iv in goal_intervals(run) if iv.family == "CLEAN-MACHINE"][0]
    start = [iv for iv in goal_intervals(run) if iv.family == "START-MACHINE"][0]
    assert clean.promise_based, clean
    assert clean.dispatched < start.finished, (clean, start)   # formulated early, moving already


def test_scenario4_failed_handover_times_out() -> None:
    scn = entry("scenario4").scenario()
    for seed in range(40):
        run = simulate(scn, seed, scheduler="random")
        names = [st.name for st in run.steps]
        if "stall_agent" in names and "timeout_action" in names:
            clean = [iv for iv in goal_intervals(run) if iv.family == "CLEAN-MACHINE"]
            assert any(iv.outcome == "FAILED" for iv in clean), clean
            return
    pytest.fail("no seed produced a stall of WALL-E followed by R2D2's timeout")


def test_disabled_step_raises() -> None:
    scn = entry("scenario1").scenario()
    s = initial_state(scn)
    with pytest.raises(IllegalStep):
        apply_step(scn, s, Step("dispatch_goal", 0))


@pytest.mark.slow   # 17 s each: the default suite stays under 15 minutes
@pytest.mark.parametrize("configuration", ["apr2022", "dec2021"])
def test_xenonite_completes_and_promises_are_not_slower(configuration: str) -> None:
    with_p, without = [], []
    for seed in range(3):
        a = simulate(xenonite(configuration), seed, scheduler="effects-first")
        b = simulate(xenonite(configuration, promises=False), seed, scheduler="effects-first")
        for run in (a, b):
            assert run.status == "completed", (configuration, seed, run.status)
            containers = [x for x in run.final.shared_facts if x[0] == "container-at"]
            assert all(x[1][1] == "STORAGE-INPUT" for x in containers) and len(containers) == 5
        with_p.append(a.makespan)
        without.append(b.makespan)
    assert sorted(with_p)[1] <= sorted(without)[1], (with_p, without)


def test_bad_input_is_a_clear_error() -> None:
    with pytest.raises(InputError, match="unknown configuration"):
        xenonite("jan2020")


def _cli(*args: str, stdin: str = "") -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "promisecheck.cli.main", *args], input=stdin,
                          capture_output=True, text=True, timeout=300)


def test_cli_formula_answers_json() -> None:
    req = {"semantics": "cx", "objects": {"thing": ["A"]}, "facts": [["p3", "A"]],
           "promises": [{"atom": ["p1", "A"], "negated": False, "valid_at": 1030, "goal": "G1@R1"},
                        {"atom": ["p2", "A"], "negated": False, "valid_at": 1010, "goal": "G2@R2"}],
           "now": 1000, "lookahead": 31, "formula": "(and (p1 A) (p2 A) (p3 A))"}
    out = _cli("formula", stdin=json.dumps(req))
    assert out.returncode == 0, out.stderr
    got = json.loads(out.stdout)
    assert (got["satisfied"], got["from"], got["formulable"]) == (False, 1030, True), got


def test_cli_check_exit_codes_and_trace(tmp_path) -> None:
    trace = tmp_path / "cx.itf.json"
    out = _cli("check", "--engine", "bmc", "bug-take-delayed-resource", "--depth", "12",
               "--trace", str(trace))
    assert out.returncode == 1, (out.returncode, out.stderr[-500:])
    assert "resources_held_exclusively" in out.stdout and trace.exists()
    rep = _cli("replay", str(trace))
    assert rep.returncode == 0, rep.stderr
    bad = _cli("check", "no-such-scenario")
    assert bad.returncode == 3 and "unknown scenario" in bad.stderr, bad.stderr
    neg = _cli("check", "scenario1", "--pending-timeout", "-3")
    assert neg.returncode == 3 and "pending-timeout" in neg.stderr, neg.stderr


def test_cli_bad_arguments_are_bad_input_not_unknown() -> None:
    for argv in (("check", "scenario1", "--engine", "nope"), ("check", "scenario1", "--depth", "x"),
                 ("finding", "no-such-finding"), ("frobnicate",)):
        out = _cli(*argv)
        assert out.returncode == 3, (argv, out.returncode, out.stderr[-300:])
        assert "Traceback" not in out.stderr, out.stderr


def test_cli_bfs_engine_agrees_with_bmc_on_a_planted_bug() -> None:
    got = {}
    for engine in ("bmc", "bfs"):
        out = _cli("check", "bug-lock-kept-on-failure", "--engine", engine, "--depth", "15")
        assert out.returncode == 1, (engine, out.stderr[-300:])
        got[engine] = [ln.split()[0:3] for ln in out.stdout.splitlines() if ln.startswith("  ")][:6]
    assert got["bmc"] == got["bfs"], got


def test_cli_finding_replays_and_draws(tmp_path) -> None:
    png = tmp_path / "f.png"
    out = _cli("finding", "xenonite-fill-container-mine-promise", "--tail", "3", "--timeline", str(png))
    assert out.returncode == 1, out.stderr[-300:]
    assert "VIOLATED: promises_kept" in out.stdout and png.stat().st_size > 0, out.stdout[-500:]


def test_cli_finding_trace_replays_with_its_own_scenario(tmp_path) -> None:
    """The stalled-robot finding needs its may_stall robot: replay must rebuild that scenario."""
    trace = tmp_path / "stall.itf.json"
    out = _cli("finding", "xenonite-stalled-robot-deadlock", "--tail", "1", "--trace", str(trace))
    assert out.returncode == 1 and trace.exists(), out.stderr[-300:]
    rep = _cli("replay", str(trace))
    assert rep.returncode == 0 and "every state matches" in rep.stdout, rep.stderr[-300:]
