"""The command line under bad and unusual input: one-line errors with exit 3, never a
traceback; output paths checked before the run; budgets and limits honoured; options that
do not apply refused (README.md, "Exit codes")."""
from __future__ import annotations

import importlib
import io
import json
import subprocess
import sys
import warnings
from pathlib import Path

import pytest

from promisecheck.model.errors import InputError
from promisecheck.model.formula import ground, ground_size, parse_formula
from promisecheck.model.simulate import RunStatus, simulate
from promisecheck.scenarios.catalogue import entry

BAD_INPUT = 3
# the module, not the function that promisecheck.cli exports under the same name
cli = importlib.import_module("promisecheck.cli.main")


@pytest.fixture(autouse=True)
def in_tmp_path(tmp_path, monkeypatch) -> None:
    """Commands with default output paths (pddl --out .) write into the test's folder."""
    monkeypatch.chdir(tmp_path)


def run(capsys, *argv: str) -> tuple[int, str, str]:
    """(exit code, stdout, stderr) of the command line, in-process."""
    code = cli.main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def _error_lines(err: str) -> list[str]:
    """stderr without the engines' progress lines."""
    return [ln for ln in err.splitlines() if not ln.startswith("depth ")]


def assert_bad_input(capsys, argv: tuple[str, ...], fragment: str) -> str:
    """argv is refused: exit 3, one error line containing fragment, no traceback."""
    code, out, err = run(capsys, *argv)
    lines = _error_lines(err)
    assert code == BAD_INPUT, (argv, code, out[-300:], err[-300:])
    assert len(lines) == 1 and lines[0].startswith("promisecheck: error: "), (argv, err)
    assert fragment in lines[0], (argv, fragment, lines[0])
    assert "Traceback" not in err, err
    return lines[0]


# --- numbers -------------------------------------------------------------------------------

@pytest.mark.parametrize("value", ["nan", "inf", "-inf", "0", "-1", "abc", ""])
def test_check_budget_must_be_finite_and_positive(capsys, value: str) -> None:
    assert_bad_input(capsys, ("check", "scenario1", "--depth", "1", "--budget", value),
                     "--budget")


def test_simulate_budget_must_be_finite_and_positive(capsys) -> None:
    assert_bad_input(capsys, ("simulate", "scenario1", "--budget", "nan"), "--budget")


def test_a_huge_bfs_depth_is_refused_not_a_memory_error(capsys) -> None:
    line = assert_bad_input(capsys, ("check", "scenario1", "--engine", "bfs", "--depth",
                                     "1000000000"), "--depth")
    assert str(cli.MAX_DEPTH) in line, line


def test_the_deepest_allowed_depth_runs(capsys) -> None:
    """MAX_DEPTH itself is accepted: scenario1's state space is exhausted long before it."""
    code, out, err = run(capsys, "check", "scenario1", "--engine", "bfs", "--depth",
                         str(cli.MAX_DEPTH), "--property", "lifecycle_legal")
    assert code == 0 and "proved" in out, (code, out[-300:], err[-300:])


@pytest.mark.parametrize("argv,fragment", [
    (("finding", "xenonite-deliver-filled-late", "--tail", "-3"), "--tail"),
    (("pddl", "scenario1", "--agent", "WALL-E", "--goal", "START-MACHINE", "--at", "-1"),
     "--at"),
    (("check", "scenario1", "--pending-timeout", "-3"), "--pending-timeout"),
    (("check", "scenario1", "--max-states", "0", "--engine", "bfs"), "--max-states"),
    (("simulate", "scenario1", "--max-steps", "0"), "--max-steps"),
    (("check", "scenario1", "--depth", "9" * 5000), "--depth"),
])
def test_negative_and_absurd_counts_are_refused(capsys, argv, fragment) -> None:
    assert_bad_input(capsys, argv, fragment)


def test_pddl_at_after_the_end_of_the_run_is_refused(tmp_path, capsys) -> None:
    line = assert_bad_input(capsys, ("pddl", "scenario1", "--agent", "WALL-E", "--goal",
                                     "START-MACHINE", "--at", "100000", "--out", str(tmp_path)),
                            "after the end")
    assert "--at 100000" in line and not list(tmp_path.iterdir()), line


# --- options that do not apply ---------------------------------------------------------------

@pytest.mark.parametrize("command", ["check", "simulate", "pddl"])
@pytest.mark.parametrize("option", [("--robots", "2"), ("--containers", "2"),
                                    ("--configuration", "dec2021")])
def test_catalogue_scenarios_refuse_xenonite_sizes(capsys, command, option) -> None:
    extra = ("--agent", "WALL-E", "--goal", "START-MACHINE") if command == "pddl" else ()
    line = assert_bad_input(capsys, (command, "scenario1", *option, *extra), option[0])
    assert "xenonite only" in line, line


def test_xenonite_accepts_its_sizes(capsys) -> None:
    code, out, err = run(capsys, "check", "--engine", "bmc", "xenonite", "--robots", "1", "--containers", "1",
                         "--depth", "0", "--property", "lifecycle_legal")
    assert code == 0, (code, out[-300:], err[-300:])


@pytest.mark.parametrize("argv,fragment", [
    (("--engine", "bfs", "--solver", "fresh-bv"), "--solver"),
    (("--max-states", "10"), "--max-states"),
    (("--engine", "bmc", "--max-states", "10"), "--max-states"),
])
def test_options_of_the_other_engine_are_refused(capsys, argv, fragment) -> None:
    line = assert_bad_input(capsys, ("check", "scenario1", "--depth", "1", *argv), fragment)
    assert "applies to --engine" in line, line


def test_planner_timeout_without_planner_is_refused(capsys) -> None:
    assert_bad_input(capsys, ("simulate", "scenario1", "--planner-timeout", "3"),
                     "--planner-timeout")


# --- output paths ------------------------------------------------------------------------

def _through_a_file(tmp_path: Path) -> Path:
    regular = tmp_path / "regular"
    regular.write_text("x")
    return regular


@pytest.mark.parametrize("option,name", [("--trace", "t.itf.json"), ("--timeline", "t.png")])
@pytest.mark.parametrize("where", ["proc", "file", "missing"])
def test_unwritable_output_paths_are_refused_before_the_run(tmp_path, capsys, option, name,
                                                            where) -> None:
    """The scenario has a violation at depth 10: a refused path means nothing was checked
    (no progress line, no verdict), and no folder was created."""
    folder = {"proc": Path("/proc/no-such-dir"), "file": _through_a_file(tmp_path),
              "missing": tmp_path / "a" / "b"}[where]
    code, out, err = run(capsys, "check", "--engine", "bmc", "bug-take-delayed-resource", "--depth", "10",
                         option, str(folder / name))
    assert code == BAD_INPUT and out == "" and "depth" not in err, (code, out[-200:], err)
    assert str(folder / name) in err and "Traceback" not in err, err
    assert not (tmp_path / "a").exists(), list(tmp_path.iterdir())


@pytest.mark.parametrize("path", ["/proc/cx.itf.json", "/proc/no-such-dir/cx.png"])
def test_paths_directly_under_proc_are_refused(capsys, path) -> None:
    option = "--timeline" if path.endswith(".png") else "--trace"
    assert_bad_input(capsys, ("check", "scenario1", "--depth", "1", option, path), path)


def test_a_timeline_that_is_not_png_is_refused_before_the_run(capsys) -> None:
    code, out, err = run(capsys, "check", "--engine", "bmc", "bug-take-delayed-resource", "--depth", "10",
                         "--timeline", "x.txt")
    assert code == BAD_INPUT and out == "" and ".png" in err, (code, out[-200:], err)


def test_a_folder_is_not_an_output_file(tmp_path, capsys) -> None:
    assert_bad_input(capsys, ("check", "scenario1", "--trace", str(tmp_path)), "folder")


def test_a_file_that_is_not_a_trace_is_not_overwritten(tmp_path, capsys) -> None:
    mine = tmp_path / "notes.json"
    mine.write_text('{"mine": true}')
    assert_bad_input(capsys, ("check", "bug-take-delayed-resource", "--depth", "10",
                              "--trace", str(mine)), "refusing to overwrite")
    assert mine.read_text() == '{"mine": true}', mine.read_text()


@pytest.mark.parametrize("where", ["proc", "file"])
def test_pddl_out_must_be_a_writable_folder(tmp_path, capsys, where) -> None:
    out = {"proc": "/proc/no-such-dir/p", "file": str(_through_a_file(tmp_path))}[where]
    assert_bad_input(capsys, ("pddl", "scenario1", "--agent", "WALL-E", "--goal",
                              "START-MACHINE", "--out", out), "--out")


def test_pddl_creates_only_the_last_folder_and_names_force(tmp_path, capsys) -> None:
    out = tmp_path / "p"
    argv = ("pddl", "scenario1", "--agent", "WALL-E", "--goal", "CLEAN-MACHINE(C1)", "--out",
            str(out))
    code, _, err = run(capsys, *argv)
    assert code == 0 and (out / "problem.pddl").exists(), (code, err)
    assert_bad_input(capsys, argv, "--force")
    code, _, err = run(capsys, *argv, "--force")
    assert code == 0, (code, err)
    deep = tmp_path / "q" / "r"
    assert_bad_input(capsys, argv[:-1] + (str(deep),), "--out")
    assert not (tmp_path / "q").exists()


def test_nothing_to_write_is_said(tmp_path, capsys) -> None:
    trace, png = tmp_path / "t.itf.json", tmp_path / "t.png"
    code, out, _ = run(capsys, "check", "--engine", "bmc", "scenario1", "--depth", "2", "--trace", str(trace),
                       "--timeline", str(png))
    assert code == 0, (code, out)
    assert f"nothing written to {trace}" in out and f"nothing written to {png}" in out, out
    assert not trace.exists() and not png.exists(), list(tmp_path.iterdir())


def test_check_writes_trace_and_timeline_without_warnings(tmp_path, capsys) -> None:
    trace, png = tmp_path / "t.itf.json", tmp_path / "t.png"
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        code, out, err = run(capsys, "check", "--engine", "bmc", "bug-take-delayed-resource", "--depth", "12",
                             "--trace", str(trace), "--timeline", str(png))
    assert code == 1, (code, err[-300:])
    assert json.loads(trace.read_text())["#meta"]["source"] == "promisecheck"
    assert png.stat().st_size > 0, out
    shown = [f"{w.category.__name__}: {w.message}" for w in caught]
    assert shown == [] and "Warning" not in err, (shown, err[-300:])


def test_check_and_finding_report_through_one_function(tmp_path, capsys, monkeypatch) -> None:
    """Issue 9, item 6: the trace/ITF/timeline code of both commands is cli.report's."""
    seen = []
    monkeypatch.setattr(cli, "report_violation",
                        lambda shown, outputs, sa, **kw: seen.append((shown.property, outputs)))
    run(capsys, "check", "--engine", "bmc", "bug-take-delayed-resource", "--depth",
        "12")   # per-mutex answers
    run(capsys, "finding", "xenonite-deliver-filled-late", "--trace", str(tmp_path / "f.json"))
    got = [p for p, _ in seen]
    assert got == ["resources_held_exclusively", "promises_kept"], got
    assert seen[1][1].trace == tmp_path / "f.json", seen


# --- formula ---------------------------------------------------------------------------------

REQUEST = {"now": 1, "formula": "(p A)", "facts": [["p", "A"]]}


def test_formula_huge_integer_literal_is_an_error(tmp_path, capsys) -> None:
    f = tmp_path / "big.json"
    f.write_text('{"now": 1' + "0" * 5000 + ', "formula": "(p)"}')
    line = assert_bad_input(capsys, ("formula", str(f)), "digits")
    assert line.startswith(f"promisecheck: error: {f}:1:9: "), line


def test_formula_non_utf8_file_is_an_error(tmp_path, capsys) -> None:
    f = tmp_path / "bad.json"
    f.write_bytes(b'{"now": 1, "formula": "(p \xff)"}')
    assert_bad_input(capsys, ("formula", str(f)), "not UTF-8")


def test_formula_file_with_byte_order_mark(tmp_path, capsys) -> None:
    f = tmp_path / "bom.json"
    f.write_bytes(b"\xef\xbb\xbf" + json.dumps(REQUEST).encode())
    code, out, err = run(capsys, "formula", str(f))
    assert code == 0 and json.loads(out)["satisfied"] is True, (code, out, err)


@pytest.mark.parametrize("argv", [("formula", "-"), ("formula",)])
def test_formula_reads_standard_input(capsys, monkeypatch, argv) -> None:
    data = b"\xef\xbb\xbf" + json.dumps(REQUEST).encode()
    monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(io.BytesIO(data), encoding="utf-8"))
    code, out, err = run(capsys, *argv)
    assert code == 0 and json.loads(out)["satisfied"] is True, (code, out, err)


@pytest.mark.parametrize("goal", ["G", "G@", "@R", "G@R@S", "G @R", ""])
def test_formula_goal_must_be_goal_at_agent(tmp_path, capsys, goal) -> None:
    req = {**REQUEST, "promises": [{"atom": ["q"], "valid_at": 3, "goal": goal}]}
    f = tmp_path / "r.json"
    f.write_text(json.dumps(req))
    assert_bad_input(capsys, ("formula", str(f)), "promises[0].goal: expected a string 'goal@agent'")


def test_formula_goal_at_agent_is_accepted(tmp_path, capsys) -> None:
    req = {**REQUEST, "formula": "(q)",
           "promises": [{"atom": ["q"], "valid_at": 3, "goal": "CLEAN-MACHINE(C1)@WALL-E"}]}
    f = tmp_path / "r.json"
    f.write_text(json.dumps(req))
    code, out, err = run(capsys, "formula", str(f))
    assert code == 0 and json.loads(out)["from_goals"] == ["CLEAN-MACHINE(C1)@WALL-E"], (out, err)


def test_formula_grounding_has_a_size_limit(tmp_path, capsys) -> None:
    req = {"now": 1, "objects": {"t": [f"O{i}" for i in range(30)]},
           "formula": "(forall (?a ?b ?c ?d ?e ?f - t) (p ?a ?b ?c ?d ?e ?f))"}
    f = tmp_path / "six.json"
    f.write_text(json.dumps(req))
    line = assert_bad_input(capsys, ("formula", str(f)), "grounding would build 729000001")
    assert line.startswith(f"promisecheck: error: {f}:1:"), line


def test_ground_size_is_the_number_of_nodes_ground_builds() -> None:
    f = parse_formula("(and (q) (imply (r) (forall (?a ?b - t) (or (p ?a) (not (= ?a ?b))))))")
    objects = {"t": ["A", "B", "C"]}

    def count(g) -> int:
        kids = getattr(g, "children", None) or ((g.child,) if hasattr(g, "child") else ())
        return 1 + sum(count(k) for k in kids)
    got, want = ground_size(f, {"t": ("A", "B", "C"), "object": ("A", "B", "C")}), count(ground(f, objects))
    assert got == want, (got, want)
    with pytest.raises(InputError, match="the limit is 10"):
        ground(f, objects, max_nodes=10)


def test_an_error_quoting_control_characters_stays_one_line(tmp_path, capsys) -> None:
    """Found by the fuzz tier: a key "\x1e" (a line separator to str.splitlines) was printed raw."""
    f = tmp_path / "r.json"
    f.write_text(json.dumps({**REQUEST, "\x1e\n": 1}))
    assert_bad_input(capsys, ("formula", str(f)), "unknown key")


def test_formula_unreadable_source_is_named(tmp_path, capsys) -> None:
    assert_bad_input(capsys, ("formula", str(tmp_path)), str(tmp_path))
    assert_bad_input(capsys, ("formula", str(tmp_path / "nope.json")), "nope.json")
    assert_bad_input(capsys, ("formula", ""), "command line: expected a request file name")


# --- simulate limits -----------------------------------------------------------------------

def test_simulate_max_steps_is_a_typed_outcome_and_exit_2(capsys) -> None:
    code, out, err = run(capsys, "simulate", "scenario1", "--max-steps", "3", "--json")
    got = json.loads(out)["with_promises"]
    assert (code, got["status"], got["steps"]) == (2, "step bound", 3), (code, got, err)
    assert "stopped by --max-steps 3" in err and "makespan is unknown" in err, err


def test_simulate_budget_stops_the_run() -> None:
    scn = entry("scenario1").scenario()
    run_ = simulate(scn, 0, budget=1e-9)
    assert run_.status is RunStatus.BUDGET and run_.steps == [], (run_.status, len(run_.steps))
    whole = simulate(scn, 0, budget=60.0)
    assert whole.status is RunStatus.COMPLETED, whole.status


def test_simulate_budget_on_the_command_line(capsys) -> None:
    code, out, err = run(capsys, "simulate", "xenonite", "--budget", "0.05")
    assert code == 2 and "stopped by --budget 0.05 s" in err, (code, out, err)


# --- the process ---------------------------------------------------------------------------

def test_a_closed_pipe_is_not_a_traceback() -> None:
    """`promisecheck catalogue | head -1`: the reader is gone before anything is written."""
    entry_point = "import sys; from promisecheck.cli import main; sys.exit(main(['catalogue']))"
    proc = subprocess.Popen([sys.executable, "-c", entry_point],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    proc.stdout.close()
    err = proc.stderr.read().decode()
    code = proc.wait(timeout=120)
    assert code == 2 and err == "", (code, err[-500:])


def test_help_is_exit_0(capsys) -> None:
    code, out, _ = run(capsys, "check", "--help")
    assert code == 0 and "--max-states" in out, (code, out[:200])


def test_argument_errors_are_one_line_naming_the_command_line(capsys) -> None:
    line = assert_bad_input(capsys, ("check", "scenario1", "--engine", "nope"), "--engine")
    assert line.startswith("promisecheck: error: command line: "), line


@pytest.mark.parametrize("argv,source", [
    (("check", "no-such-scenario"), "command line"),
    (("finding", "no-such-finding"), "command line"),
    (("check", "xenonite", "--robots", "12"), "xenonite"),
    (("pddl", "scenario1", "--agent", "X", "--goal", "Y"), "command line"),
])
def test_errors_name_their_source(capsys, argv, source) -> None:
    line = assert_bad_input(capsys, argv, "")
    assert line.startswith(f"promisecheck: error: {source}: "), line
