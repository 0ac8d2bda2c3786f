"""The second reading: unified-planning's PDDL reader reads every domain and problem our
reader has read, and the two readings must agree (scenarios/up_check.py, issue 11)."""
from __future__ import annotations

import dataclasses
import glob
import os
from importlib import resources
from pathlib import Path

import pytest

from promisecheck.cli.main import main
from promisecheck.cli.scenario_files import starter_text
from promisecheck.model.errors import InputError
from promisecheck.scenarios.loader import load
from promisecheck.scenarios.pddl_domain import read_domain, read_problem
from promisecheck.scenarios.up_check import (
    _original_position,
    _Text,
    cross_check,
    our_read,
    renames,
    up_read,
)

FILES = str(resources.files("promisecheck.scenarios") / "files")
SHIPPED = sorted(glob.glob(f"{FILES}/*.cx") + glob.glob(f"{FILES}/*/*.cx"))
PROBLEM = """(define (problem p) (:domain starter)
  (:objects R2 - robot BIN - place)
  (:init (robot-at R2 BIN) (hand-free R2)))
"""


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: os.path.relpath(p, FILES))
def test_every_shipped_file_passes_the_cross_check(path):
    loaded = load(path)
    assert loaded.spec.actions, path


def test_both_xenonite_domains_agree_once_ready_is_renamed():
    """READY, a constant, shares its name with the predicate `ready`: renamed for
    unified-planning, mapped back, and then every item agrees."""
    for cfg in ("apr2022", "dec2021"):
        load(f"{FILES}/xenonite.cx", {"configuration": cfg})
        dom = read_domain(f"{FILES}/xenonite-{cfg}.pddl", "x.pddl")
        assert renames(dom, None) == {"ready": "ready-obj"}, cfg
        assert "ready" in our_read(dom, None).objects and "ready" in our_read(dom, None).predicates


def _starter(tmp: Path, problem: str | None = None) -> str:
    scenario, domain = starter_text("d.pddl")
    if problem is not None:
        (tmp / "p.pddl").write_text(problem)
        scenario = scenario.replace('(domain "d.pddl")', '(domain "d.pddl") (problem "p.pddl")')
    (tmp / "s.cx").write_text(scenario)
    (tmp / "d.pddl").write_text(domain)
    return str(tmp / "s.cx")


def test_a_problem_file_is_read_by_both(tmp_path):
    spec = load(_starter(tmp_path, PROBLEM)).spec
    assert ("robot-at", ("R2", "BIN")) in spec.shared_facts, spec.shared_facts
    prob = read_problem(str(tmp_path / "p.pddl"), "p.pddl")
    assert ("robot-at", ("r2", "bin")) in our_read(read_domain(str(tmp_path / "d.pddl"), "d"),
                                                   prob).init


def _planted(tmp_path, change) -> str:
    """cross_check on the starter domain after `change` has falsified our reader's result."""
    _starter(tmp_path, PROBLEM)
    os.chdir(tmp_path)
    dom, prob = read_domain("d.pddl", "d.pddl"), read_problem("p.pddl", "p.pddl")
    change(dom, prob)
    with pytest.raises(InputError) as e:
        cross_check(dom, prob)
    return str(e.value)


def test_a_planted_arity_difference_is_named_at_our_position(tmp_path):
    def drop_place(dom, prob):
        dom.predicates["robot-at"] = ("robot",)
    got = _planted(tmp_path, drop_place)
    assert got == ("d.pddl:6:6: predicate 'robot-at': unified-planning's PDDL reader reads "
                   "(robot place), promisecheck's reader (robot); expected both readers to agree"), got


def test_a_planted_duration_difference_is_named(tmp_path):
    def slower(dom, prob):
        dom.actions["move"].duration = 7.0
    got = _planted(tmp_path, slower)
    assert got == ("d.pddl:12:15: action 'move': unified-planning's PDDL reader reads a durative "
                   "action of duration 5 with parameters (?r - robot ?from - place ?to - place), "
                   "promisecheck's reader a durative action of duration 7 with parameters "
                   "(?r - robot ?from - place ?to - place); expected both readers to agree"), got


def test_a_planted_missing_fact_is_named(tmp_path):
    def forget(dom, prob):
        prob.init.pop()
    got = _planted(tmp_path, forget)
    assert got == ("p.pddl:1:1: unified-planning's PDDL reader reads the initial fact "
                   "(hand-free r2); expected both readers to agree"), got


def test_a_problem_unified_planning_refuses_is_an_input_error(tmp_path, capsys):
    """Our reader reads a problem for its objects and initial state only; unified-planning
    also reads its goal, and refuses an unknown object there: exit 3, one line."""
    bad = PROBLEM.replace("(hand-free R2)))", "(hand-free R2)) (:goal (holding R2 NOTHING)))")
    path = _starter(tmp_path, bad)
    os.chdir(tmp_path)
    assert main(["lint", os.path.basename(path)]) == 3
    err = capsys.readouterr().err
    assert err == ("promisecheck: error: p.pddl:3:63: unified-planning's PDDL reader rejects "
                   "this: Found invalid expression: nothing\n"), err


def test_a_position_in_renamed_text_maps_back():
    t = _Text("(p READY x)\n(q y)", "(p READY-obj x)\n(q y)", [(3, 5, 9)])
    assert [_original_position(t, 1, c) for c in (2, 4, 8, 14)] == [(1, 2), (1, 4), (1, 4), (1, 10)]
    assert _original_position(t, 2, 4) == (2, 4)


def test_the_reading_is_cached():
    up_read.cache_clear()
    load(f"{FILES}/catalogue/scenario1.cx")
    load(f"{FILES}/catalogue/scenario2.cx")
    info = up_read.cache_info()
    assert (info.misses, info.hits) == (1, 1), info


def test_skipping_the_check_reads_the_same_spec():
    a = load(f"{FILES}/starter.cx").spec
    b = load(f"{FILES}/starter.cx", up_check=False).spec
    assert dataclasses.asdict(a) == dataclasses.asdict(b)
