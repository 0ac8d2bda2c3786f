"""The shipped scenario files are the source of truth: they compile to exactly what the Python
definitions did (frozen in tests/reference/), and the commands accept a file."""
from __future__ import annotations

import dataclasses
import importlib.util
import json
import os
import sys
from pathlib import Path

import pytest

from promisecheck.cli.main import main
from promisecheck.model.scenario import compile_scenario
from promisecheck.model.simulate import simulate
from promisecheck.scenarios import catalogue
from promisecheck.scenarios.xenonite import xenonite_file, xenonite_spec

REF = Path(__file__).parent / "reference"


def _module(name: str):
    spec = importlib.util.spec_from_file_location(f"reference_{name}", REF / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[f"reference_{name}"] = mod     # dataclasses look their module up
    spec.loader.exec_module(mod)
    return mod


OLD_XEN, OLD_CAT = _module("xenonite_py"), _module("catalogue_py")


def _differences(a, b) -> list[str]:
    """Fields of two ScenarioSpecs that differ, with evidence: all but the source label and
    planner_prune, which the Python definition encoded in its source label (see
    test_xenonite_prunes_start_machine_in_apr2022_only)."""
    out = []
    for f in dataclasses.fields(a):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if f.name not in ("source", "planner_prune") and x != y:
            out.append(f"{f.name}: {x!r:.300} != {y!r:.300}")
    return out


@pytest.mark.parametrize("cfg", ["apr2022", "dec2021"])
@pytest.mark.parametrize("robots,containers,promises", [(3, 5, True), (3, 5, False), (1, 1, True),
                                                        (2, 7, True), (9, 20, False)])
def test_xenonite_file_equals_the_python_definition(cfg, robots, containers, promises):
    old = OLD_XEN.xenonite_spec(cfg, robots, containers, promises)
    new = xenonite_spec(cfg, robots, containers, promises)
    assert _differences(old, new) == [], _differences(old, new)


def test_xenonite_prunes_start_machine_in_apr2022_only():
    """What planning/expander.py used to read off the source label "xenonite:apr2022"."""
    got = {cfg: xenonite_spec(cfg).planner_prune for cfg in ("apr2022", "dec2021")}
    assert got == {"apr2022": ("start-machine",), "dec2021": ()}, got
    assert OLD_XEN.xenonite_spec("apr2022").source == "xenonite:apr2022"


@pytest.mark.parametrize("cfg", ["apr2022", "dec2021"])
def test_xenonite_compiles_to_the_same_scenario(cfg):
    old = compile_scenario(OLD_XEN.xenonite_spec(cfg, 1, 2))
    new = compile_scenario(xenonite_spec(cfg, 1, 2))
    assert dataclasses.replace(old, spec=None) == dataclasses.replace(new, spec=None)


def test_a_planted_difference_is_seen():
    """The comparison can fail: one lookahead changed is reported."""
    old = OLD_XEN.xenonite_spec()
    g = dataclasses.replace(old.goal_classes[0], lookahead=31)
    changed = dataclasses.replace(old, goal_classes=(g,) + old.goal_classes[1:])
    assert [d.split(":")[0] for d in _differences(old, changed)] == ["goal_classes"]


@pytest.mark.parametrize("old", OLD_CAT.CATALOGUE, ids=lambda e: e.name)
def test_catalogue_file_equals_the_python_entry(old):
    new = catalogue.entry(old.name)
    assert _differences(OLD_CAT.mini_spec(old.name, old.knobs), new.scenario().spec) == []
    got = (new.description, new.expected, new.depth, new.planted, new.slow)
    assert got == (old.description, old.expected, old.depth, old.planted, old.slow), got


@pytest.mark.parametrize("knobs", [dict(starters=(), cleaners=()),
                                   dict(robots=("WALL-E",), starters=("WALL-E",), cleaners=()),
                                   dict(start_may_fail=True, move_duration=1, may_stall=("R2D2",))])
def test_mini_variants_equal_the_python_definition(knobs):
    old = OLD_CAT.mini_spec("x", OLD_CAT.Mini(**knobs))
    new = catalogue.mini_spec("x", catalogue.Mini(**knobs))
    assert _differences(old, new) == []


def _json_out(capsys, argv) -> dict:
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


def test_simulate_the_xenonite_file_gives_todays_makespans(capsys):
    """279 s with per-mutex lock answers (the default since issue 12: the extra answer steps
    change the seeded interleaving); atomic locks give the 278 s measured before."""
    r = _json_out(capsys, ["simulate", xenonite_file(), "--json"])
    got = (r["with_promises"]["makespan"], r["without_promises"]["makespan"])
    assert got == (279, 300), got
    spec = xenonite_spec()
    atomic = dataclasses.replace(spec, options=dataclasses.replace(spec.options, locks="atomic"))
    run = simulate(compile_scenario(atomic), 0, scheduler="effects-first")
    assert run.makespan == 278, run.makespan
    a = _json_out(capsys, ["simulate", xenonite_file(), "--configuration", "dec2021", "--json"])
    b = _json_out(capsys, ["simulate", "xenonite", "--configuration", "dec2021", "--json"])
    got = [(x["with_promises"]["makespan"], x["without_promises"]["makespan"]) for x in (a, b)]
    assert got[0] == got[1], got


def test_new_then_check_in_an_empty_folder(tmp_path, capsys):
    os.chdir(tmp_path)
    assert main(["new", "mine.cx"]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mine-domain.pddl", "mine.cx"]
    assert main(["check", "mine.cx", "--depth", "5"]) == 0
    before = (tmp_path / "mine.cx").read_bytes()
    capsys.readouterr()
    assert main(["new", "mine.cx"]) == 3
    assert capsys.readouterr().err == ("promisecheck: error: mine.cx: exists already; not "
                                       "overwritten (choose another name)\n")
    assert (tmp_path / "mine.cx").read_bytes() == before


def test_new_refuses_when_only_the_domain_exists(tmp_path):
    os.chdir(tmp_path)
    (tmp_path / "mine-domain.pddl").write_text("mine")
    assert main(["new", "mine.cx"]) == 3
    assert [p.name for p in tmp_path.iterdir()] == ["mine-domain.pddl"]
    assert (tmp_path / "mine-domain.pddl").read_text() == "mine"


def test_trace_names_the_file_and_replay_notices_a_change(tmp_path, capsys):
    import shutil
    shutil.copytree(Path(xenonite_file()).parent, tmp_path / "files")
    scen = str(tmp_path / "files" / "catalogue" / "promise-late.cx")
    trace = str(tmp_path / "t.json")
    assert main(["check", scen, "--depth", "14", "--property", "promises_kept",
                 "--trace", trace]) == 1
    meta = json.loads(Path(trace).read_text())["#meta"]["scenario_args"]
    assert meta["scenario_file"] == os.path.abspath(scen), meta
    assert len(meta["scenario_sha256"]) == 64, meta
    capsys.readouterr()
    assert main(["replay", trace]) == 0
    assert "note" not in capsys.readouterr().err
    with open(tmp_path / "files" / "running-example.cx", "a") as fh:
        fh.write("; edited\n")
    assert main(["replay", trace]) == 0
    err = capsys.readouterr().err
    assert "changed since the trace was written" in err and "promise-late.cx" in err, err


def test_pddl_of_a_file(tmp_path, capsys):
    assert main(["pddl", xenonite_file(), "--agent", "WALL-E", "--goal",
                 "FILL-CONTAINER-REGOLITH-MINE1(C1)", "--out", str(tmp_path)]) == 0
    assert "(:durative-action move" in next(tmp_path.glob("*domain*.pddl")).read_text()


def test_lint_warns_about_unused_and_unproducible(tmp_path, capsys):
    from promisecheck.cli.scenario_files import starter_text
    scenario, domain = starter_text("d.pddl")
    domain = domain.replace("(hand-free ?r - robot))",
                            "(hand-free ?r - robot) (broken ?r - robot)\n"
                            "    (jammed ?r - robot) (spare ?r - robot) (idle-flag ?r - robot))")
    domain = domain.replace("  (:durative-action drop",
                            "  (:durative-action jam :parameters (?r - robot)\n"
                            "    :duration (= ?duration 1) :condition (at start (spare ?r))\n"
                            "    :effect (at end (jammed ?r)))\n  (:durative-action drop")
    scenario = scenario.replace("(offset 12))",
                                "(offset 12))\n    (promise (broken ?r) (offset 1))")
    scenario = scenario.replace("(end (part-at", "(goal-class NEVER (parameters ?r - robot)\n"
                                "    (precondition (jammed ?r)) (plan (move ?r SHELF MACHINE)))\n"
                                "  (end (part-at")
    (tmp_path / "d.pddl").write_text(domain)
    (tmp_path / "s.cx").write_text(scenario)
    os.chdir(tmp_path)
    assert main(["lint", "s.cx"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out == [
        "d.pddl:10:45: warning: unused predicate 'idle-flag': no condition, effect, fact, promise "
        "or goal mentions it",
        "s.cx:18:5: warning (heuristic): goal class BRING-PART promises (broken ?r), which no "
        "action effect can produce",
        "s.cx:20:15: warning (heuristic): no reachable fact can formulate goal class NEVER: e.g. "
        "(jammed R1) is never reached",
        "s.cx: loads and type-checks; 3 warning(s)"], out
