"""The shipped scenario files are the source of truth: they compile to exactly what the Python
definitions did (their output frozen in tests/reference/scenario_snapshots.json), and the commands
accept a file."""
from __future__ import annotations

import dataclasses
import json
import os
from pathlib import Path

import pytest
from snapshot_codec import decode_knobs, encode, field_hashes

from promisecheck.cli.main import main
from promisecheck.model.scenario import compile_scenario
from promisecheck.model.simulate import simulate
from promisecheck.scenarios import catalogue
from promisecheck.scenarios.xenonite import xenonite_file, xenonite_spec

SNAP = json.loads((Path(__file__).parent / "reference" / "scenario_snapshots.json").read_text())
IGNORED = ("source", "planner_prune")


def _differences(old: dict, new) -> list[str]:
    """Fields where a ScenarioSpec differs from a frozen one, with evidence: all but the source
    label and planner_prune, which the Python definition encoded in its source label (see
    test_xenonite_prunes_start_machine_in_apr2022_only)."""
    enc = encode(new)
    assert enc["$type"] == old["$type"] == "ScenarioSpec"
    return [f"{k}: {json.dumps(old.get(k))[:300]} != {json.dumps(enc.get(k))[:300]}"
            for k in sorted(set(old) | set(enc)) if k not in IGNORED and old.get(k) != enc.get(k)]


@pytest.mark.parametrize("case", SNAP["xenonite_spec"], ids=lambda c: "-".join(map(str, c["args"])))
def test_xenonite_file_equals_the_python_definition(case):
    cfg, robots, containers, promises = case["args"]
    diff = _differences(case["spec"], xenonite_spec(cfg, robots, containers, promises))
    assert diff == [], diff


def test_xenonite_prunes_start_machine_in_apr2022_only():
    """What planning/expander.py used to read off the source label "xenonite:apr2022"."""
    got = {cfg: xenonite_spec(cfg).planner_prune for cfg in ("apr2022", "dec2021")}
    assert got == {"apr2022": ("start-machine",), "dec2021": ()}, got
    assert SNAP["xenonite_source"] == "xenonite:apr2022"


@pytest.mark.parametrize("case", SNAP["xenonite_compiled"], ids=lambda c: c["args"][0])
def test_xenonite_compiles_to_the_same_scenario(case):
    cfg, robots, containers = case["args"]
    new = field_hashes(dataclasses.replace(compile_scenario(xenonite_spec(cfg, robots, containers)),
                                           spec=None))
    assert [k for k in new if new[k] != case["field_sha256"].get(k)] == []
    assert set(new) == set(case["field_sha256"])


def test_a_planted_difference_is_seen():
    """The comparison can fail: one lookahead changed is reported, and only it."""
    spec = xenonite_spec()
    g = dataclasses.replace(spec.goal_classes[0], lookahead=spec.goal_classes[0].lookahead + 1)
    changed = dataclasses.replace(spec, goal_classes=(g,) + spec.goal_classes[1:])
    old = next(c["spec"] for c in SNAP["xenonite_spec"] if c["args"] == ["apr2022", 3, 5, True])
    assert [d.split(":")[0] for d in _differences(old, changed)] == ["goal_classes"]
    til = dataclasses.replace(spec, options=dataclasses.replace(spec.options, til_planning=True))
    assert [d.split(":")[0] for d in _differences(old, til)] == ["options"]   # a field added later
    late = dataclasses.replace(spec, options=dataclasses.replace(spec.options, latency=1))
    assert [d.split(":")[0] for d in _differences(old, late)] == ["options"]
    compiled = dataclasses.replace(compile_scenario(xenonite_spec("apr2022", 1, 2)), spec=None)
    moved = dataclasses.replace(compiled, slots=compiled.slots[1:])
    case = SNAP["xenonite_compiled"][0]
    assert [k for k, v in field_hashes(moved).items() if v != case["field_sha256"][k]] == ["slots"]


@pytest.mark.parametrize("case", SNAP["catalogue"], ids=lambda c: c["name"])
def test_catalogue_file_equals_the_python_entry(case):
    new = catalogue.entry(case["name"])
    assert _differences(case["spec"], new.scenario().spec) == []
    got = encode((new.description, new.expected, new.depth, new.planted, new.slow))
    assert got == case["entry"], (got, case["entry"])


def test_every_catalogue_entry_is_frozen():
    assert sorted(c["name"] for c in SNAP["catalogue"]) == sorted(e.name for e in catalogue.CATALOGUE)


@pytest.mark.parametrize("case", SNAP["mini"], ids=lambda c: ",".join(k for k, _ in c["knobs"]["$dict"]))
def test_mini_variants_equal_the_python_definition(case):
    new = catalogue.mini_spec("x", catalogue.Mini(**decode_knobs(case["knobs"])))
    assert _differences(case["spec"], new) == []


def _json_out(capsys, argv) -> dict:
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


@pytest.mark.slow   # 20 s: the default suite stays under 15 minutes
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
    assert main(["check", "--engine", "bmc", "mine.cx", "--depth", "5"]) == 0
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
    assert main(["check", "--engine", "bmc", scen, "--depth", "14", "--property", "promises_kept",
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
