"""The `cx` scheduler: the CX's own deterministic choice (docs/cx.md §13) — phase of the
second, recency, salience, goal priority, then the most recently formulated goal."""
from __future__ import annotations

import json
from dataclasses import replace

from promisecheck.cli.main import main
from promisecheck.model.executive import enabled_steps
from promisecheck.model.scenario import Scenario, compile_scenario
from promisecheck.model.simulate import cx_chooser, simulate
from promisecheck.scenarios import catalogue
from promisecheck.scenarios.xenonite import xenonite


def _twin_start(priorities: tuple[float, float]) -> Scenario:
    """scenario1 (one robot, M1 FILLED) with a second START-MACHINE class listed after the
    first: both pass in the robot's first burst, one slot each."""
    spec = catalogue.entry("scenario1").scenario().spec
    start = next(g for g in spec.goal_classes if g.name == "START-MACHINE")
    first = replace(start, priority=priorities[0])
    twin = replace(start, name="START-MACHINE-B", priority=priorities[1])
    rest = tuple(g for g in spec.goal_classes if g.name != "START-MACHINE")
    return compile_scenario(replace(spec, goal_classes=(first, twin) + rest))


def _first_goal(scn: Scenario) -> str:
    run = simulate(scn, scheduler="cx", max_steps=1)
    offered = {scn.slots[st.arg("goal")].cls for st in enabled_steps(scn, run.states[0])
               if st.name == "formulate_goals"}
    assert offered == {"START-MACHINE", "START-MACHINE-B"}, offered
    return scn.slots[run.steps[0].arg("goal")].cls


def test_recency_decides_between_equal_priorities():
    """Equal priorities: the TRY-ALL commits to the most recently formulated goal, and a
    burst formulates in slot order, so the class listed last wins."""
    got = _first_goal(_twin_start((10.0, 10.0)))
    assert got == "START-MACHINE-B", got


def test_priority_decides_before_recency():
    got = _first_goal(_twin_start((20.0, 10.0)))
    assert got == "START-MACHINE", got


def test_an_agent_runs_to_quiescence_before_the_next_one():
    """The paper's Scenario 2: WALL-E formulates first (scenario order), then, as the agent
    that acted last, locks and dispatches before R2D2 formulates; R2D2 is rejected."""
    scn = catalogue.entry("scenario2").scenario()
    run = simulate(scn, scheduler="cx", max_steps=9)
    got = [st.label(scn.agents) for st in run.steps]
    assert got == ["formulate_goals(WALL-E, goal=0)", "request_locks(WALL-E)",
                   "grant_lock(WALL-E, resource=M1)", "grant_lock(WALL-E, resource=PROMISE-M1)",
                   "dispatch_goal(WALL-E)", "start_action(WALL-E, duration=4)",
                   "formulate_goals(R2D2, goal=2)", "reject_goal(R2D2)",
                   "retract_goal(R2D2)"], got


def test_an_ending_action_comes_before_any_reasoning():
    """At one second, every action that ends applies its effects before any agent reasons."""
    scn = xenonite("apr2022", 2, 2)
    run = simulate(scn, scheduler="cx", max_steps=600)
    for st, s in zip(run.steps, run.states):
        if st.name not in ("finish_action", "end_scenario", "advance_time"):
            ends = [e for e in enabled_steps(scn, s) if e.name == "finish_action"]
            assert ends == [], (s.now, st, ends)


def test_the_same_run_for_every_seed():
    scn = xenonite("apr2022", 2, 2)
    a, b = (simulate(scn, seed, scheduler="cx") for seed in (0, 12345))
    assert a.status == "completed", a.status
    assert a.steps == b.steps, next((x, y) for x, y in zip(a.steps, b.steps) if x != y)


def test_only_enabled_nominal_steps_are_chosen():
    """A chooser over enabled_steps: never failure injection, the shortest duration."""
    k = catalogue.Mini(start_may_fail=True, may_stall=("R2D2",))
    spec = catalogue.mini_spec("cx-nominal", k)
    acts = tuple(replace(a, duration=(3, 7)) if a.name == "move" else a for a in spec.actions)
    scn = compile_scenario(replace(spec, actions=acts))
    choose = cx_chooser(scn)
    run = simulate(scn, chooser=choose)
    assert run.status == "completed", run.status
    for st, s in zip(run.steps, run.states):
        steps = enabled_steps(scn, s)
        assert st in steps, (st, steps)
        assert st.name not in ("fail_action", "stall_agent"), st
        if st.name == "start_action":
            lowest = min(e.arg("duration") for e in steps if e.name == "start_action"
                         and e.agent == st.agent)
            assert st.arg("duration") == lowest, (st, lowest)
    moves = [st.arg("duration") for st in run.steps if st.name == "start_action"]
    assert 3 in moves, moves


def test_simulate_xenonite_with_the_cx_scheduler(capsys):
    """The makespans docs/xenonite.md §12 reports beside the paper's 284.4 s / 303 s."""
    got = {}
    for cfg in ("apr2022", "dec2021"):
        assert main(["simulate", "xenonite", "--configuration", cfg, "--scheduler", "cx",
                     "--json"]) == 0
        r = json.loads(capsys.readouterr().out)
        got[cfg] = (r["with_promises"]["makespan"], r["without_promises"]["makespan"])
    assert got == {"apr2022": (282, 300), "dec2021": (250, 272)}, got


def test_with_latency_every_answer_arrives_at_its_deadline():
    """With latency 2 the CX's answers (lock answers, plans, promise replication) come
    exactly 2 s after the request under the cx scheduler, not at once (which the executive
    also allows); with latency 0 the run is today's."""
    from promisecheck.model.steps import BY_NAME
    scn = catalogue.entry("scenario1").scenario().with_options(latency=2)
    run = simulate(scn, 0, scheduler="cx")
    answers = [(s.now, s.agents[st.agent].goal.asked_at) for st, s in zip(run.steps, run.states)
               if BY_NAME[st.name].latent]
    assert answers and all(now == asked + 2 for now, asked in answers), answers
    plain = catalogue.entry("scenario1").scenario()
    assert simulate(plain, 0, scheduler="cx").steps == simulate(
        plain.with_options(latency=0), 0, scheduler="cx").steps
