"""The provers (proofs/unbounded.py): proved only with a certificate that z3 and yices
re-check, a tampered certificate is rejected, and no planted bug is ever proved."""
from __future__ import annotations

import json

import pytest
import z3

from promisecheck.cli.main import main
from promisecheck.proofs.certificate import Certificate, check_certificate, conditions
from promisecheck.proofs.system import ScenarioSystem
from promisecheck.proofs.unbounded import prove
from promisecheck.scenarios.catalogue import CATALOGUE, entry


@pytest.mark.parametrize("engine,prop", [("pdr", "resources_held_exclusively"),
                                         ("pdr", "lifecycle_legal"),
                                         ("kind", "resources_held_exclusively")])
def test_scenario3_is_proved_with_a_checked_certificate(engine, prop):
    v = prove(entry("scenario3").scenario(), (prop,), engine, budget=120)[prop]
    assert v.status == "proved", v
    assert v.certificate is not None and v.certificate.checks == {"z3": "unsat", "yices": "unsat"}, (
        v.certificate.checks)


def test_a_certificate_that_proves_nothing_is_rejected():
    """`true` is inductive but does not exclude the bad states: both solvers say so."""
    system = ScenarioSystem(entry("scenario3").scenario())
    cert = check_certificate(system, Certificate("resources_held_exclusively", z3.BoolVal(True), "test"))
    assert not cert.confirmed, cert.checks
    assert cert.checks["z3"].startswith("sat on Inv ⇒ ¬bad_state"), cert.checks
    assert cert.checks["yices"].startswith("sat on Inv ⇒ ¬bad_state"), cert.checks


def test_one_conjunct_that_is_not_inductive_sinks_the_whole_certificate():
    """The re-check asks each conjunct of Inv′ on its own: a proved invariant with one more
    conjunct that holds initially but is not kept (`ended` stays false) is rejected by both
    solvers on the inductiveness condition, and the proved invariant alone is confirmed."""
    system = ScenarioSystem(entry("scenario3").scenario())
    v = prove(entry("scenario3").scenario(), ("resources_held_exclusively",), "kind", budget=120)
    good = v["resources_held_exclusively"].certificate.invariant
    ended = next(x for x in system.vars_of(0) if str(x) == "ended@0")
    bad = z3.And(good, ended == z3.BoolVal(False))
    assert len(conditions(system, bad, "resources_held_exclusively")[1].goals) > 10
    cert = check_certificate(system, Certificate("resources_held_exclusively", bad, "test"))
    assert cert.checks == {"z3": "sat on Inv ∧ T ⇒ Inv′", "yices": "sat on Inv ∧ T ⇒ Inv′"}, cert.checks
    again = check_certificate(system, Certificate("resources_held_exclusively", good, "test"))
    assert again.confirmed, again.checks


def test_a_planted_bug_is_violated_with_a_replayed_trace_not_proved():
    e = entry("bug-promises-at-formulation")
    v = prove(e.scenario(), ("promise_graph_acyclic",), "pdr", budget=120)["promise_graph_acyclic"]
    assert v.status == "violated" and v.trace is not None, v
    assert len(v.trace.steps) == v.depth, (len(v.trace.steps), v.depth)


def test_certify_round_trip_and_tampering(tmp_path, capsys):
    argv = ["check", "scenario3", "--engine", "pdr", "--property", "resources_held_exclusively",
            "--certificates", str(tmp_path), "--budget", "120"]
    assert main(argv) == 0, capsys.readouterr()
    path = tmp_path / "resources_held_exclusively.cert.json"
    assert main(["certify", str(path)]) == 0, capsys.readouterr()
    assert "re-checked: proved" in capsys.readouterr().out
    doc = json.loads(path.read_text())
    doc["invariant_smt2"] = "(assert true)"
    bad = tmp_path / "bad.cert.json"
    bad.write_text(json.dumps(doc))
    assert main(["certify", str(bad)]) == 4, capsys.readouterr()
    doc["invariant_smt2"] = "(declare-fun nosuch@0 () Bool) (assert nosuch@0)"
    bad.write_text(json.dumps(doc))
    assert main(["certify", str(bad)]) == 3
    assert "variables this scenario does not have: nosuch@0" in capsys.readouterr().err


def test_check_json_is_one_object_per_property(capsys):
    assert main(["check", "--engine", "bmc", "scenario1", "--depth", "3", "--json", "--property",
                 "deadlock_freedom",
                 "--property", "lifecycle_legal"]) == 0
    rows = [json.loads(line) for line in capsys.readouterr().out.splitlines() if line.startswith("{")]
    assert [(r["property"], r["verdict"], r["depth"]) for r in rows] == [
        ("deadlock_freedom", "no counterexample up to depth", 3),
        ("lifecycle_legal", "no counterexample up to depth", 3)], rows


def test_check_json_with_a_violation_keeps_stdout_json(capsys):
    """The readable counterexample goes to stderr: every stdout line is one JSON object."""
    assert main(["check", "--engine", "bmc", "bug-lock-kept-on-failure", "--depth", "16",
                 "--json", "--property", "timeout_soundness"]) == 1
    got = capsys.readouterr()
    rows = [json.loads(line) for line in got.out.splitlines() if line.strip()]
    assert [(r["property"], r["verdict"], r["depth"]) for r in rows] == [
        ("timeout_soundness", "violated", 15)], rows
    assert "counterexample (replayed on the executive)" in got.err


@pytest.mark.slow
@pytest.mark.parametrize("engine,horizon", [("kind", False), ("pdr", False), ("kind", True)])
@pytest.mark.parametrize("e", [e for e in CATALOGUE if "violated" in e.expected.values()],
                         ids=lambda e: e.name)
def test_no_planted_bug_is_ever_proved(engine, horizon, e):
    """Over the plain system and over HorizonSystem, with every property's extra lemmas."""
    bad = tuple(p for p, v in e.expected.items() if v == "violated")
    for p, v in prove(e.scenario(), bad, engine, budget=20, horizon=horizon).items():
        assert v.status in ("violated", "unknown"), (e.name, p, v)
        if v.status == "violated":
            assert v.trace is not None, v


def test_auto_takes_the_first_definitive_answer_of_either_engine():
    """The bounded search and pdr in two processes: a planted bug's violation comes from the
    bounded process (replayed), the proof of another property from PDR with its certificate
    parsed back and confirmed."""
    from promisecheck.proofs.portfolio import portfolio
    got = portfolio(entry("bug-promises-at-formulation").scenario(),
                    ("promise_graph_acyclic", "resources_held_exclusively"), 8, 120)
    acyclic, exclusive = got["promise_graph_acyclic"], got["resources_held_exclusively"]
    assert acyclic.status == "violated" and acyclic.trace is not None, acyclic
    assert exclusive.status == "proved", exclusive
    assert exclusive.certificate.confirmed, exclusive.certificate.checks


def test_houdini_keeps_only_inductive_lemmas():
    """The lock table (owner = a iff a acquired r) is inductive in scenario3; where a failed
    goal keeps its locks (planted bug), an owner holds what no goal has acquired, and the
    lemma is dropped rather than used."""
    from promisecheck.proofs.lemmas import candidates, houdini, lock_table
    for name, survives in (("scenario3", True), ("bug-lock-kept-on-failure", False)):
        system = ScenarioSystem(entry(name).scenario())
        kept = {n for n, _ in houdini(system, candidates(system.enc))}
        table = {n for n, _ in lock_table(system.enc)}
        assert (table <= kept) == survives, (name, table - kept)


def test_auto_is_the_default_and_stops_at_the_first_definitive_answer(capsys):
    """No --engine: BMC and the prover side by side; BMC's replayed violation decides, so
    the run ends without waiting for the prover."""
    assert main(["check", "bug-reject-to-formulated", "--property", "lifecycle_legal",
                 "--depth", "12"]) == 1
    out = capsys.readouterr().out
    assert "(engine auto," in out and "lifecycle_legal" in out and "violated at depth" in out, out
