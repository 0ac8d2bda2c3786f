"""The explicit search's proofs as stored certificates (proofs/closed_set.py): a proved verdict
carries its closed set, the set is re-checked by z3 and Yices on a system rebuilt from its
description, and a set that is not closed, or that is relabelled to a property the scenario
violates, is refused by both solvers; `check --certificates` writes it and `certify` re-checks
it from the file alone."""
from __future__ import annotations

import copy
import json

import pytest

from promisecheck.cli.main import main
from promisecheck.proofs.closed_set import (
    ClosedSetCertificate,
    check_closed_set,
    closed_set_system,
)
from promisecheck.proofs.explicit import check_explicit
from promisecheck.proofs.verdict import PROVED, VIOLATED
from promisecheck.scenarios.catalogue import entry


def _proved(name: str, **kw) -> tuple:
    scn = entry(name).scenario()
    got = {v.property: v for v in check_explicit(scn, **kw)}
    return scn, got


def _recheck(scn, cert: ClosedSetCertificate) -> dict:
    fresh = copy.deepcopy(cert)
    fresh.checks = {}
    return check_closed_set(closed_set_system(cert.system, scn), fresh).checks


def test_a_proof_carries_a_closed_set_that_both_solvers_confirm_again() -> None:
    scn, got = _proved("scenario3", depth=40)
    assert all(v.status == PROVED for v in got.values()), [v.describe() for v in got.values()]
    cert = got["deadlock_freedom"].certificate
    assert isinstance(cert, ClosedSetCertificate) and cert.size == 34 and cert.init == 0
    assert set(cert.properties) == set(got), cert.properties
    assert _recheck(scn, cert) == {"z3": "unsat", "yices": "unsat"}


def test_a_set_that_is_not_closed_is_refused_by_both_solvers() -> None:
    scn, got = _proved("scenario3", depth=40)
    cert = copy.deepcopy(got["promises_kept"].certificate)
    u = next(i for i, nx in enumerate(cert.nexts) if nx)
    cert.nexts[u] = cert.nexts[u][1:]              # one successor link dropped
    checks = _recheck(scn, cert)
    assert checks["z3"].startswith("sat on I ∧ T ⇒ I′"), checks
    assert checks["yices"].startswith("sat on I ∧ T ⇒ I′"), checks


@pytest.mark.parametrize("name", ["bug-take-delayed-resource", "promise-late"])
def test_a_set_relabelled_to_a_violated_property_is_refused(name) -> None:
    """The entry's other properties are proved by its closed set; the same set does not
    certify its planted property (a state claim, then a step claim), which the search
    violates."""
    e = entry(name)
    scn, got = _proved(e.name, depth=200)
    assert got[e.planted].status == VIOLATED, got[e.planted].describe()
    proved = next(v for v in got.values() if v.status == PROVED)
    cert = copy.deepcopy(proved.certificate)
    cert.properties = (e.planted,)
    checks = _recheck(scn, cert)
    assert checks["z3"] != "unsat" and checks["yices"] != "unsat", checks


def test_relative_search_proof_round_trips_through_a_file(tmp_path, capsys) -> None:
    argv = ["check", "scenario1", "--engine", "bfs", "--time", "relative", "--property",
            "deadlock_freedom", "--certificates", str(tmp_path)]
    assert main(argv) == 0, capsys.readouterr()
    out = capsys.readouterr().out
    path = tmp_path / "deadlock_freedom.cert.json"
    assert f"certificate of deadlock_freedom written to {path}" in out, out
    doc = json.loads(path.read_text())
    assert (doc["kind"], doc["engine"], doc["system"]["system"]) == (
        "closed-set", "bfs-relative", "horizon"), doc["system"]
    assert main(["certify", str(path)]) == 0
    assert "re-checked: proved" in capsys.readouterr().out
    before = path.read_bytes()
    assert main(argv) == 3                         # refused before the run, never overwritten
    assert "refusing to overwrite" in capsys.readouterr().err
    assert path.read_bytes() == before


def test_a_tampered_file_is_rejected_and_a_malformed_one_is_an_input_error(tmp_path, capsys
                                                                            ) -> None:
    assert main(["check", "scenario3", "--engine", "bfs", "--property", "lifecycle_legal",
                 "--certificates", str(tmp_path)]) == 0
    capsys.readouterr()
    path = tmp_path / "lifecycle_legal.cert.json"
    doc = json.loads(path.read_text())
    bad = tmp_path / "bad.json"
    tampered = dict(doc, successors=[[] for _ in doc["successors"]])
    bad.write_text(json.dumps(tampered))
    assert main(["certify", str(bad)]) == 4
    got = capsys.readouterr()
    assert "does not confirm: sat on I ∧ T ⇒ I′" in got.out and "REJECTED" in got.err, got
    for change, says in ((dict(system={"system": "cubic"}), "#system.system must be"),
                         (dict(successors=[[999]] * len(doc["successors"])), "out of range"),
                         (dict(members_smt2="(assert nosuch@0)"), "not SMT-LIB2"),
                         (dict(kind="pile"), "#kind: expected")):
        bad.write_text(json.dumps(dict(doc, **change)))
        assert main(["certify", str(bad)]) == 3, change
        err = capsys.readouterr().err
        assert says in err and str(bad) in err and "Traceback" not in err, err


@pytest.mark.parametrize("engine", ["bmc", "swarm"])
def test_engines_that_never_prove_refuse_certificates(engine, tmp_path, capsys) -> None:
    assert main(["check", "scenario1", "--engine", engine, "--certificates", str(tmp_path)]) == 3
    assert "--certificates applies to" in capsys.readouterr().err


def test_certify_max_states_bounds_the_certificate(capsys) -> None:
    """Past the limit the closed set is not certified, so nothing is proved (the bounded
    verdict says why); the option is refused for engines that certify no closed set."""
    assert main(["check", "scenario3", "--engine", "bfs", "--property", "deadlock_freedom",
                 "--certify-max-states", "10"]) == 0
    out = capsys.readouterr().out
    assert "no counterexample up to depth 30" in out and " proved (" not in out, out
    assert "but not proved: 34 states are too many to certify (limit 10)" in out, out
    assert main(["check", "scenario3", "--engine", "bmc", "--certify-max-states", "10"]) == 3
    assert "--certify-max-states applies to --engine bfs only" in capsys.readouterr().err


# ---------------------------------------------------------------------------- in parts
def test_parts_in_processes_certify_what_one_process_certifies(monkeypatch) -> None:
    """`--workers 2`: the same verdicts and the same closed set as one process; a link
    dropped in the second part is refused there, by both solvers."""
    from promisecheck.proofs import closed_set
    monkeypatch.setattr(closed_set, "MIN_PART", 5)
    scn, one = _proved("scenario3", depth=40)
    _, two = _proved("scenario3", depth=40, workers=2)
    assert {n: v.status for n, v in two.items()} == {n: v.status for n, v in one.items()}
    a, b = one["deadlock_freedom"].certificate, two["deadlock_freedom"].certificate
    assert (a.nexts, a.init, a.size) == (b.nexts, b.init, b.size) and len(b.members_z) > 2
    fresh = copy.deepcopy(b)
    fresh.checks = {}
    assert check_closed_set(closed_set_system(b.system, scn), fresh, workers=2).checks == {
        "z3": "unsat", "yices": "unsat"}
    cut = copy.deepcopy(b)
    u = max(i for i, nx in enumerate(cut.nexts) if nx)
    assert u >= cut.size // 2
    cut.nexts[u] = cut.nexts[u][1:]
    cut.checks = {}
    checks = check_closed_set(closed_set_system(b.system, scn), cut, workers=2).checks
    assert checks["z3"].startswith("sat on I ∧ T ⇒ I′") and f"(member {u})" in checks["z3"], checks
    assert checks["yices"].startswith("sat on I ∧ T ⇒ I′"), checks


def _part_raises(lo, hi, report):
    if lo:
        raise ValueError("planted")
    return lo


def _part_dies(lo, hi, report):
    if lo:
        import os
        os._exit(3)
    return lo


def test_a_part_that_fails_or_dies_is_reported_not_lost(monkeypatch) -> None:
    from promisecheck.proofs import closed_set
    monkeypatch.setattr(closed_set, "MIN_PART", 1)
    seen = []
    got = closed_set.in_parts(9, 3, lambda lo, hi, report: (report(hi - lo, "z3"), (lo, hi))[1],
                              lambda done, solver: seen.append(done))
    assert got[0][0] == 0 and got[-1][1] == 9 and len(got) > 3, got   # more parts than workers
    assert all(a[1] == b[0] for a, b in zip(got, got[1:])), got        # consecutive, in order
    assert seen and max(seen) <= 9, seen
    with pytest.raises(closed_set.PartFailed, match=r"members 1\.\.1: ValueError: planted"):
        closed_set.in_parts(2, 2, _part_raises)
    with pytest.raises(closed_set.PartFailed, match=r"members 1\.\.1 ended \(exit code 3\)"):
        closed_set.in_parts(2, 2, _part_dies)


def test_yices_asks_one_goal_at_a_time_once_a_run_of_many_is_slow(monkeypatch) -> None:
    """A run of many goals past its time (here at once) is given up and each goal is its own
    query, with the same answers: unsat when every goal follows, else the failing one's."""
    import z3

    from promisecheck.proofs import certificate
    from promisecheck.proofs.certificate import Condition, yices_check_goals
    x, y = z3.BitVecs("x@0 y@1", 8)
    holds = tuple(y != x + k for k in range(2, 6))
    fails = holds + (y == x + 2,)
    premises = (x + 1 == y,)
    assert yices_check_goals(Condition("c", premises, holds), 60) == "unsat"
    assert yices_check_goals(Condition("c", premises, fails), 60) == "sat"
    runs = []
    real = certificate._run_yices
    monkeypatch.setattr(certificate, "_run_yices",
                        lambda script, flags, t: runs.append(flags) or real(script, flags, t))
    monkeypatch.setattr(certificate, "PARSE_S", 0.0)
    monkeypatch.setattr(certificate, "SLOW_GOAL_S", 0.0)
    assert yices_check_goals(Condition("c", premises, holds), None) == "unsat"
    assert runs == [["--incremental"]] + [certificate.ALONE_FLAGS] * len(holds), runs
    assert yices_check_goals(Condition("c", premises, fails), None) == "sat"


def test_certify_reads_a_gzip_compressed_file(tmp_path, capsys) -> None:
    """A large closed set compresses well (Xenonite 2 × 2: 272 MB, 52 MB by gzip -1), so
    `certify` reads the file compressed too; a damaged one is an input error."""
    import gzip
    assert main(["check", "scenario3", "--engine", "bfs", "--property", "lifecycle_legal",
                 "--certificates", str(tmp_path)]) == 0
    capsys.readouterr()
    raw = (tmp_path / "lifecycle_legal.cert.json").read_bytes()
    packed = tmp_path / "lifecycle_legal.cert.json.gz"
    packed.write_bytes(gzip.compress(raw))
    assert main(["certify", str(packed)]) == 0
    assert "re-checked: proved" in capsys.readouterr().out
    cut = tmp_path / "cut.json.gz"
    cut.write_bytes(packed.read_bytes()[:len(packed.read_bytes()) // 2])
    assert main(["certify", str(cut)]) == 3
    err = capsys.readouterr().err
    assert "not a readable certificate" in err and str(cut) in err and "Traceback" not in err
