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


def _goals():
    """T: y′ = x + z over state 0's x, z; members fix x and z; claims about y′."""
    import z3
    x, z, y = z3.BitVec("x@0", 8), z3.BitVec("z@0", 8), z3.BitVec("y@1", 8)
    holds = tuple(z3.Implies(z3.And(x == k, z == 2 * k, z3.ULE(x, 200)), y != 3 * k + 1)
                  for k in range(38))
    fails = holds[:30] + (z3.Implies(z3.And(x == 5, z == 1), y == 7),) + holds[30:]
    return (y == x + z,), (x, z), holds, fails


def test_yices_answers_the_same_with_the_premises_as_a_function(monkeypatch) -> None:
    """Goals member ⇒ claim asked with T applied to the member's values get the answers of
    T asserted as it is: unsat when every goal follows, sat when one does not (in the middle
    of 39, in chunks of 8); each goal asks two questions (the values, then the claim)."""
    from promisecheck.proofs import certificate
    from promisecheck.proofs.certificate import Condition, yices_check_goals
    premises, over, holds, fails = _goals()
    monkeypatch.setattr(certificate, "CHUNK_GOALS", 8)
    runs: list[int] = []
    real_stream = certificate._stream_yices
    monkeypatch.setattr(certificate, "_stream_yices", lambda script, flags, n, d: runs.append(
        n) or real_stream(script, flags, n, d))
    for way in (over, ()):
        runs.clear()
        assert yices_check_goals(Condition("c", premises, holds, way), 60) == "unsat"
        assert sum(runs) == len(holds) * (2 if way else 1) and max(runs) <= 16, runs
        assert yices_check_goals(Condition("c", premises, fails, way), 60) == "sat"
    script, n = certificate._Premises(premises, over).asks(holds[:1])
    assert certificate.MACRO in script and n == 2, script


def test_yices_refuses_values_a_member_does_not_give(monkeypatch) -> None:
    """The values put into T are checked against the member by Yices itself: with a wrong
    one a goal that holds is not confirmed; a run out of time is unknown, not unsat."""
    from promisecheck.proofs import certificate
    from promisecheck.proofs.certificate import Condition, yices_check_goals
    premises, over, holds, _ = _goals()
    real = certificate._values
    monkeypatch.setattr(certificate, "_values", lambda member, ids: {
        k: "#x09" for k in real(member, ids)})
    got = yices_check_goals(Condition("c", premises, holds[3:4], over), 60)
    assert got.startswith("sat (goal 0: its member does not imply the values"), got
    monkeypatch.setattr(certificate, "_values", real)
    assert yices_check_goals(Condition("c", premises, holds[3:4], over), 60) == "unsat"
    monkeypatch.setattr(certificate, "_stream_yices", lambda script, flags, n, d: (
        ["unsat"] * 3, "timeout"))
    assert yices_check_goals(Condition("c", premises, holds, over), 60) == "unknown (timeout)"


def test_a_yices_run_past_its_time_is_stopped_with_its_answers(tmp_path, monkeypatch) -> None:
    """`_stream_yices` reads answers as they come and stops the run at its deadline; what the
    solver said before that is kept, and a reply that is no answer is an error."""
    import time

    from promisecheck.proofs import certificate
    slow = tmp_path / "slow-solver"
    slow.write_text("#!/bin/sh\ncat > /dev/null\necho unsat\necho unsat\nexec sleep 30\n")
    slow.chmod(0o755)
    monkeypatch.setattr(certificate, "SECOND_SOLVER", str(slow))
    t = time.monotonic()
    assert certificate._stream_yices("(check-sat)", [], 5, time.monotonic() + 1.0) == (
        ["unsat", "unsat"], "timeout")
    assert time.monotonic() - t < 10      # stopped, not waited for: the fake sleeps 30 s
    broken = tmp_path / "broken-solver"
    broken.write_text("#!/bin/sh\ncat > /dev/null\necho unsat\necho '(error \"x\")'\n")
    broken.chmod(0o755)
    monkeypatch.setattr(certificate, "SECOND_SOLVER", str(broken))
    answers, why = certificate._stream_yices("(check-sat)", [], 5, time.monotonic() + 30)
    assert answers == ["unsat"] and why.startswith("error: (error"), why
    short = tmp_path / "short-solver"
    short.write_text("#!/bin/sh\ncat > /dev/null\necho unsat\n")
    short.chmod(0o755)
    monkeypatch.setattr(certificate, "SECOND_SOLVER", str(short))
    answers, why = certificate._stream_yices("(check-sat)", [], 3, time.monotonic() + 30)
    assert answers == ["unsat"] and "ended after 1 of 3" in why, why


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
