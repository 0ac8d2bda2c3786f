"""promisecheck sweep and synthesize (docs/sweeps.md): what each parameter changes, bad
names refused with exit 3, results written point by point and resumed, never overwritten,
bisection only after a monotone grid, and the boundary's two witnesses."""
from __future__ import annotations

import importlib
import json

import pytest

from promisecheck.cli.synthesize import Search, grid_values
from promisecheck.model.errors import InputError
from promisecheck.proofs.jobs import Job, build, run_job
from promisecheck.proofs.parameters import apply_params, base_spec, check_names

cli = importlib.import_module("promisecheck.cli.main")
BAD_INPUT = 3
PROMISE_LATE = ["promise-late", "--property", "promises_kept", "--depth", "14"]


def run(capsys, *argv: str) -> tuple[int, str, str]:
    code = cli.main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


# ------------------------------------------------------------------------------ parameters
def test_each_parameter_changes_what_it_names() -> None:
    spec = base_spec("scenario4", {}, {})
    got = apply_params(spec, {"pending_timeout": 7, "lookahead[CLEAN-MACHINE]": 3,
                              "offset[START-MACHINE:0]": 11, "duration[move]": 2,
                              "duration_max[start-machine]": 9})
    cls = {g.name: g for g in got.goal_classes}
    act = {a.name: a for a in got.actions}
    assert got.options.pending_timeout == 7, got.options
    assert cls["CLEAN-MACHINE"].lookahead == 3, cls["CLEAN-MACHINE"]
    assert cls["START-MACHINE"].promises[0].offset == 11, cls["START-MACHINE"].promises
    assert act["move"].duration == (2, 2), act["move"]
    assert act["start-machine"].duration == (4, 9), act["start-machine"]
    assert cls["START-MACHINE"].lookahead == spec.goal_classes[0].lookahead   # untouched


def test_xenonite_family_names_and_sizes() -> None:
    job = Job("xenonite", (("configuration", "apr2022"), ("robots", 2), ("containers", 2)),
              (("robots", 1), ("offset[DELIVER:1]", 3)), ("promises_kept",), 0)
    scn = build(job)
    delivers = [g for g in scn.spec.goal_classes if g.family == "DELIVER"]
    assert len(scn.spec.agents) == 1, scn.spec.agents
    assert delivers and all(g.promises[1].offset == 3 for g in delivers), delivers


def test_unknown_parameter_is_one_line_naming_what_exists(capsys) -> None:
    code, out, err = run(capsys, "sweep", "scenario4", "--param", "lookahed[CLEAN-MACHINE]=1..2",
                         "--property", "timeout_soundness")
    assert code == BAD_INPUT, (code, err)
    assert len(err.strip().splitlines()) == 1, err
    assert "lookahed[CLEAN-MACHINE]" in err and "lookahead[CLEAN-MACHINE]" in err, err
    with pytest.raises(InputError, match="robots"):
        check_names(base_spec("scenario4", {}, {}), False, ["robots"])


@pytest.mark.parametrize("param", ["pending_timeout=5..2", "pending_timeout=a..b",
                                   "pending_timeout", "pending_timeout=1..3:0"])
def test_bad_ranges_are_bad_input(capsys, param: str) -> None:
    code, _, err = run(capsys, "sweep", "scenario4", "--param", param,
                       "--property", "timeout_soundness")
    assert code == BAD_INPUT and "Traceback" not in err, (code, err)


# ------------------------------------------------------------------------------ results file
def test_sweep_writes_each_point_and_resume_skips_them(capsys, tmp_path) -> None:
    out = tmp_path / "r.jsonl"
    code, table, _ = run(capsys, "sweep", *PROMISE_LATE, "--param", "offset[START-MACHINE:0]=4..5",
                         "--out", str(out))
    lines = [json.loads(x) for x in out.read_text().splitlines()]
    assert code == 1 and len(lines) == 2, (code, lines)
    status = {r["point"]["offset[START-MACHINE:0]"]: r["verdicts"]["promises_kept"]["status"]
              for r in lines}
    assert status == {4: "violated", 5: "no counterexample up to depth"}, status
    assert "VIOLATED@13" in table and "ok-to-depth 14" in table, table
    with open(out, "a") as f:
        f.write('{"point": {"offset')          # a sweep killed in the middle of a line
    code, _, err = run(capsys, "sweep", *PROMISE_LATE, "--param", "offset[START-MACHINE:0]=4..6",
                       "--out", str(out), "--resume")
    lines = [json.loads(x) for x in out.read_text().splitlines()]
    assert "2 of 3 points already" in err and "[1/1]" in err, err
    assert [r["point"]["offset[START-MACHINE:0]"] for r in lines] == [4, 5, 6], lines


def test_results_file_is_never_overwritten(capsys, tmp_path) -> None:
    out = tmp_path / "r.jsonl"
    out.write_text("mine\n")
    code, _, err = run(capsys, "sweep", *PROMISE_LATE, "--param", "offset[START-MACHINE:0]=5",
                       "--out", str(out))
    assert code == BAD_INPUT and "--resume" in err, (code, err)
    code, _, err = run(capsys, "sweep", *PROMISE_LATE, "--param", "offset[START-MACHINE:0]=5",
                       "--out", str(out), "--resume")
    assert code == BAD_INPUT and "line 1" in err, (code, err)
    assert out.read_text() == "mine\n"


def test_resume_refuses_a_different_sweep(capsys, tmp_path) -> None:
    out = tmp_path / "r.jsonl"
    run(capsys, "sweep", *PROMISE_LATE, "--param", "offset[START-MACHINE:0]=5", "--out", str(out))
    code, _, err = run(capsys, "sweep", "promise-late", "--property", "promises_kept", "--depth",
                       "8", "--param", "offset[START-MACHINE:0]=5", "--out", str(out), "--resume")
    assert code == BAD_INPUT and "different sweep" in err, (code, err)


def test_plot_is_written(capsys, tmp_path) -> None:
    png = tmp_path / "s.png"
    code, out, _ = run(capsys, "sweep", "promise-late", "--property", "promises_kept",
                       "--property", "lifecycle_legal", "--depth", "2",
                       "--param", "offset[START-MACHINE:0]=4..5", "--plot", str(png))
    assert code == 0 and png.read_bytes()[:4] == b"\x89PNG", (code, out)


# ------------------------------------------------------------------------------ synthesize
def test_synthesize_prints_the_boundary_with_both_witnesses(capsys) -> None:
    code, out, _ = run(capsys, "synthesize", *PROMISE_LATE, "--param", "offset[START-MACHINE:0]",
                       "--range", "3..7", "--grid", "2")
    assert code == 0, out
    assert "smallest offset[START-MACHINE:0] for which promises_kept holds: 5" in out, out
    assert "at offset[START-MACHINE:0]=5: no counterexample up to depth 14 [bounded check, not a " \
           "proof]" in out, out
    assert "at offset[START-MACHINE:0]=4: violated at depth 13" in out, out
    assert "VIOLATED: promises_kept" in out, out      # the replayed trace is printed


def _verdict(ok: bool) -> dict:
    status = "no counterexample up to depth" if ok else "violated"
    return {"status": status, "depth": 3, "text": status, "trace": None}


class _Stub(Search):
    """A search over made-up verdicts: `truth(v)` says whether P holds at v."""

    def __init__(self, truth, grid: list[int], largest: bool = False) -> None:
        job = Job("scenario4", (), (("pending_timeout", 0),), ("timeout_soundness",), 1)
        super().__init__(job, "pending_timeout", "timeout_soundness", largest,
                         {v: _verdict(truth(v)) for v in grid})
        self.truth, self.asked = truth, []

    def check(self, value: int) -> dict:
        self.asked.append(value)
        self.verdict.setdefault(value, _verdict(self.truth(value)))
        return self.verdict[value]


def test_non_monotone_grid_is_reported_with_both_witnesses_and_no_bisection(capsys) -> None:
    s = _Stub(lambda v: v in (0, 20), [0, 10, 20, 30])
    assert s.run() == 1
    out = capsys.readouterr().out
    assert "not monotone: timeout_soundness holds at pending_timeout=0 but is violated at " \
           "pending_timeout=10" in out, out
    assert s.asked == [], s.asked


@pytest.mark.parametrize("largest,truth,want", [(False, lambda v: v >= 13, 13),
                                                (True, lambda v: v <= 27, 27)])
def test_bisection_finds_the_boundary(capsys, largest, truth, want) -> None:
    s = _Stub(truth, grid_values(0, 40, 5), largest)
    assert s.run() == 0
    out = capsys.readouterr().out
    word = "largest" if largest else "smallest"
    assert f"{word} pending_timeout for which timeout_soundness holds: {want}" in out, out
    beyond = want - 1 if not largest else want + 1
    assert f"at pending_timeout={beyond}: violated" in out, out


def test_unknown_is_never_an_answer(capsys) -> None:
    s = _Stub(lambda v: v > 5, [0, 10])
    s.verdict[10] = {"status": "unknown", "depth": 0, "text": "unknown: timeout", "trace": None}
    assert s.run() == 2 and "no answer" in capsys.readouterr().out


def test_a_bad_point_value_is_bad_input(capsys) -> None:
    code, _, err = run(capsys, "sweep", "scenario4", "--param", "duration_max[move]=1..2",
                       "--property", "timeout_soundness")
    assert code == BAD_INPUT and "lower bound" in err, (code, err)
    rec = run_job(Job("xenonite", (("robots", 2), ("containers", 2)), (("robots", 12),),
                      ("promises_kept",), 0))
    assert rec["verdicts"]["promises_kept"]["status"] == "unknown", rec


def test_an_interrupted_point_is_not_recorded_as_done(capsys, tmp_path, monkeypatch) -> None:
    """Ctrl-C leaves BMC's open properties unknown with reason "interrupted": such a point
    must not reach the results file, or --resume would skip it."""
    jobs = importlib.import_module("promisecheck.proofs.jobs")
    from promisecheck.proofs.verdict import INTERRUPTED, UNKNOWN, Verdict
    scn = build(Job("promise-late", (), (), ("promises_kept",), 1))
    monkeypatch.setattr(jobs, "_verdicts", lambda job: {
        "promises_kept": (scn, Verdict("promises_kept", UNKNOWN, 0, INTERRUPTED))})
    out = tmp_path / "r.jsonl"
    code, _, err = run(capsys, "sweep", *PROMISE_LATE, "--param", "offset[START-MACHINE:0]=5",
                       "--out", str(out))
    assert code == 2 and "interrupted" in err, (code, err)
    assert out.read_text() == "", out.read_text()


def test_the_swarm_engine_sweeps_and_never_says_holds(capsys) -> None:
    """Seeded deep search per point (issue 15 asked for it where BMC from the initial state
    cannot reach): offsets 3 and 4 are violated (as BMC finds); at 5 the swarm finds nothing,
    which is unknown, never a bounded "holds"."""
    code, out, _ = run(capsys, "sweep", "promise-late", "--property", "promises_kept", "--depth",
                       "6", "--engine", "swarm", "--budget", "20",
                       "--param", "offset[START-MACHINE:0]=3..5")
    rows = {ln.split()[0]: ln.split()[1] for ln in out.splitlines() if ln.startswith("offset")}
    assert rows == {"offset[START-MACHINE:0]=3": "VIOLATED@13", "offset[START-MACHINE:0]=4":
                    "VIOLATED@13", "offset[START-MACHINE:0]=5": "unknown"}, out
    assert code != 0
