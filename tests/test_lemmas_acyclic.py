"""The lemmas behind promise_graph_acyclic (proofs/lemmas.py goal_history, wait_order) and
the system they are proved over (proofs/system.py HorizonSystem): they make the claim
1-inductive where it holds, a planted bug that breaks one loses it, and a certificate over
the horizon system is re-checked against that system only."""
from __future__ import annotations

import json
from dataclasses import replace

import pytest

from promisecheck.cli.main import main
from promisecheck.model.scenario import Scenario, compile_scenario
from promisecheck.proofs.bmc import bmc
from promisecheck.proofs.certificate import write_certificate
from promisecheck.proofs.lemmas import candidates, houdini
from promisecheck.proofs.system import HorizonSystem, ScenarioSystem
from promisecheck.proofs.unbounded import prove, prove_system
from promisecheck.scenarios.catalogue import entry
from promisecheck.scenarios.xenonite import xenonite

ACYCLIC = "promise_graph_acyclic"
PAPER_LEMMA = "R2D2's goal was formulated from a dispatched goal of WALL-E"
TIMING = ("now is within the encoding's exact range",
          "WALL-E's goal past its first action was formulated in an earlier second",
          "WALL-E's stale reference to R2D2 names a past second")


def atomic(name: str) -> Scenario:
    """A catalogue scenario with Options.locks = "atomic" (all required mutexes at once)."""
    spec = entry(name).scenario().spec
    return compile_scenario(replace(spec, options=replace(spec.options, locks="atomic")))


def kept(system) -> set[str]:
    return {n for n, _ in houdini(system, candidates(system.enc, (ACYCLIC,)))}


def test_acyclicity_is_proved_by_1_induction_over_the_horizon_system():
    scn = atomic("scenario3")
    v = prove(scn, (ACYCLIC,), "kind", budget=240, horizon=True)[ACYCLIC]
    assert v.status == "proved" and v.depth == 1, v.describe()
    assert v.certificate.checks == {"z3": "unsat", "yices": "unsat"}, v.certificate.checks
    assert v.certificate.horizon == HorizonSystem(scn).horizon, v.certificate.horizon
    assert f"up to time {v.certificate.horizon}" in v.reason, v.reason


def test_the_timing_lemmas_hold_only_within_the_horizon():
    """Past the encoding's exact range times wrap (an action can end before it started), so
    the unrestricted system loses the timing lemmas the proof needs."""
    scn = atomic("scenario3")
    inside, plain = kept(HorizonSystem(scn)), kept(ScenarioSystem(scn))
    assert set(TIMING) <= inside, set(TIMING) - inside
    assert not set(TIMING) & plain, set(TIMING) & plain


@pytest.mark.slow
def test_promises_at_formulation_break_the_papers_lemma_and_nothing_is_proved():
    """bug-promises-at-formulation lets a goal be formulated from a COMMITTED one: the lemma
    "formulated from a dispatched goal" is dropped, and so acyclicity is not proved."""
    assert PAPER_LEMMA in kept(HorizonSystem(atomic("scenario3")))
    bug = atomic("bug-promises-at-formulation")
    assert PAPER_LEMMA not in kept(HorizonSystem(bug))
    for engine in ("kind", "pdr"):
        v = prove(bug, (ACYCLIC,), engine, budget=60, horizon=True)[ACYCLIC]
        assert v.status in ("violated", "unknown"), (engine, v.describe())


def test_per_mutex_locks_lose_the_wait_order_lemmas():
    """With per-mutex answers a committed goal can hold some of its mutexes and wait for the
    rest (the wait-for cycle of docs/semantics.md): the atomic-lock lemma is dropped."""
    name = "WALL-E's committed goal holds nothing or all it requires"
    assert name in kept(HorizonSystem(atomic("scenario3")))
    assert name not in kept(HorizonSystem(entry("scenario3").scenario()))


@pytest.mark.slow
def test_a_horizon_certificate_is_checked_against_the_horizon_system(tmp_path, capsys):
    """lifecycle_legal of scenario3 with the acyclicity candidates, whose invariant then
    includes the timing lemmas ("now is within the encoding's exact range")."""
    scn = entry("scenario3").scenario()
    system = HorizonSystem(scn)
    v = prove_system(system, candidates(system.enc, (ACYCLIC,)), ("lifecycle_legal",), "kind",
                     budget=240)["lifecycle_legal"]
    assert v.status == "proved", v.describe()
    v.certificate.horizon = system.horizon
    path = write_certificate(tmp_path / "c.json", v.certificate, system, {"scenario": "scenario3"})
    doc = json.loads(path.read_text())
    assert doc["horizon"] == HorizonSystem(scn).horizon, doc["horizon"]
    assert main(["certify", str(path)]) == 0, capsys.readouterr()
    assert "re-checked: proved" in capsys.readouterr().out
    doc["horizon"] = None      # the same invariant over the unrestricted system: not inductive
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(doc))
    assert main(["certify", str(bad)]) == 4, capsys.readouterr()
    doc["horizon"] = 1 << 40
    bad.write_text(json.dumps(doc))
    assert main(["certify", str(bad)]) == 3
    assert "past the encoding's exact range" in capsys.readouterr().err
    doc["horizon"] = "soon"
    bad.write_text(json.dumps(doc))
    assert main(["certify", str(bad)]) == 3
    assert "'horizon' must be an integer or null" in capsys.readouterr().err


def test_xenonite_2x2_with_per_mutex_locks_has_a_wait_for_cycle_at_depth_6():
    """Why promise_graph_acyclic is not proved on Xenonite's default (Apr-2022, per-mutex):
    both robots formulate FILL-CONTAINER of one container, ask, and each wins one of the
    container and its PROMISE twin.  A replayed counterexample, not a prover's word."""
    v = bmc(xenonite(robots=2, containers=2), (ACYCLIC,), 6)[ACYCLIC]
    assert v.status == "violated" and v.depth == 6 and v.trace is not None, v.describe()
    assert [st.name for st in v.trace.steps][-2:] == ["grant_lock", "grant_lock"], v.trace.steps
    assert "wait-for cycle" in v.reason and "PROMISE-C" in v.reason, v.reason


def test_the_atomic_lock_proof_from_the_command_line(tmp_path, capsys):
    """`--locks atomic --horizon`: the same proof as above from `check`, its certificate
    re-checked by `certify` over the recorded horizon and lock protocol; --horizon is refused
    for an engine that proves nothing."""
    argv = ["check", "scenario3", "--locks", "atomic", "--engine", "kind", "--horizon",
            "--property", ACYCLIC, "--certificates", str(tmp_path), "--budget", "240"]
    assert main(argv) == 0, capsys.readouterr()
    assert "up to time" in capsys.readouterr().out
    cert = tmp_path / f"{ACYCLIC}.cert.json"
    doc = json.loads(cert.read_text())
    assert doc["scenario_args"]["locks"] == "atomic" and doc["horizon"], doc["scenario_args"]
    assert main(["certify", str(cert)]) == 0, capsys.readouterr()
    assert "re-checked: proved" in capsys.readouterr().out
    assert main(["check", "scenario3", "--horizon", "--engine", "bmc"]) == 3
    assert "--horizon applies to --engine kind or pdr only" in capsys.readouterr().err


def test_locks_option_is_the_lock_race_switch_and_is_replayed(tmp_path, capsys):
    """scenario2: the per-mutex lock race makes a wait-for cycle, atomic locks do not; a trace
    checked with --locks atomic records it and replays under it."""
    base = ["check", "scenario2", "--engine", "bfs", "--property", ACYCLIC]
    assert main(base) == 1
    assert main(base + ["--locks", "atomic"]) == 0, capsys.readouterr()
    trace = tmp_path / "t.itf.json"
    assert main(["check", "bug-promises-at-formulation", "--engine", "bfs", "--property", ACYCLIC,
                 "--locks", "atomic", "--trace", str(trace)]) == 1
    assert json.loads(trace.read_text())["#meta"]["scenario_args"]["locks"] == "atomic"
    assert main(["replay", str(trace)]) == 0, capsys.readouterr().err
