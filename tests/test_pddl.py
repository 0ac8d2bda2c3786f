"""PDDL export: the domain, one agent's problem (view, promises as TILs, objective), and the
unified-planning problem read from that very text."""
from __future__ import annotations

from dataclasses import replace
from fractions import Fraction

import pytest

from promisecheck.model.errors import InputError
from promisecheck.model.executive import initial_state, view
from promisecheck.model.formula import to_pddl
from promisecheck.model.state import GoalRef, Promise, State
from promisecheck.planning.pddl import (
    constants,
    domain_pddl,
    names_of,
    number,
    objective,
    problem_pddl,
    promise_literals,
    read_pddl,
    reader_renames,
    rename_objects,
    up_problem,
)
from promisecheck.scenarios.xenonite import xenonite


@pytest.fixture(scope="module")
def scn():
    return xenonite("apr2022", 2, 2)


def slot_of(scn, agent: int, label_prefix: str) -> int:
    """The first slot of `agent` whose label starts with `label_prefix`."""
    for i in scn.agent_slots[agent]:
        if scn.slots[i].name.startswith(label_prefix):
            return i
    raise AssertionError(f"no slot {label_prefix} for agent {agent}")


def with_promises(scn, s: State, promises: list[tuple[tuple, bool, int]], agent: int = 1
                  ) -> State:
    """`s` with do-not-invalidate promises of `agent` that outlived their goal (orphans)."""
    slot = scn.agent_slots[agent][0]
    orphans = frozenset(Promise(GoalRef(agent, slot, 0), k, atom, neg, valid, True)
                        for k, (atom, neg, valid) in enumerate(promises))
    agents = list(s.agents)
    agents[agent] = replace(agents[agent], orphans=orphans)
    return replace(s, agents=tuple(agents))


def test_domain_declares_durative_actions_with_their_timing(scn):
    text = domain_pddl(scn)
    for req in (":typing", ":durative-actions", ":timed-initial-literals",
                ":negative-preconditions", ":equality"):
        assert req in text, req
    assert ":disjunctive-preconditions" not in text
    assert "(:durative-action move\n" in text
    move = text.split("(:durative-action move\n")[1].split("(:durative-action")[0]
    assert "(= ?duration 20)" in move, move
    assert "(at start (location-is-free ?l2))" in move
    assert "(at start (not (location-is-free ?l2)))" in move
    assert "(at end (location-is-free ?l1))" in move
    pick = text.split("(:durative-action pick-container\n")[1].split("(:durative-action")[0]
    assert "(over all (robot-at ?r CONTAINER-DEPOT))" in pick, pick
    assert "(= ?duration 2)" in pick
    assert "(robot-at ?x1 - robot ?x2 - location)" in text
    assert "(storage-is-full)" in text


def test_dec2021_durations_are_one(scn):
    text = domain_pddl(xenonite("dec2021", 2, 2))
    assert "(= ?duration 20)" not in text and "(= ?duration 15)" not in text
    assert "(at end (machine-in-state ?m OPERATING))" in text


def test_constants_are_the_types_the_actions_name(scn):
    got = constants(scn)
    assert {"BASE", "STORAGE-INPUT", "IDLE", "READY", "REGOLITH", "BYPRODUCT"} <= got, got
    assert not got & {"WALL-E", "EVE", "ARNIE", "C1", "MACHINE1"}, got
    text = problem_pddl(scn, initial_state(scn), 0, slot_of(scn, 0, "FILL-CONTAINER"))
    assert "WALL-E EVE ARNIE - robot" in text and "C1 C2 - container" in text, text
    assert "BASE" not in text.split("(:objects")[1].split("(:init")[0]


def test_problem_init_is_the_agents_view_and_the_goal_its_objective(scn):
    s = initial_state(scn)
    slot = slot_of(scn, 0, "FILL-CONTAINER-REGOLITH-MINE1(C1")
    text = problem_pddl(scn, s, 0, slot)
    init = [ln.strip() for ln in text.split("(:init")[1].split("(:goal")[0].splitlines()
            if ln.strip()]
    init[-1] = init[-1][:-1]   # the line that closes :init
    want = {"(" + " ".join((p,) + args) + ")" for p, args in view(scn, s, 0)}
    assert set(init) == want, set(init) ^ want
    assert "(robot-can-carry EVE)" not in text   # EVE's local fact is not WALL-E's
    assert "(self WALL-E)" in text
    goal = "(:goal (and (robot-at WALL-E REGOLITH-MINE1) (robot-carries WALL-E C1) " \
           "(container-filled C1 REGOLITH)))"
    assert goal in text, text


def test_promises_become_tils_at_delta(scn):
    s = replace(initial_state(scn), now=7)
    s = with_promises(scn, s, [(("machine-in-state", ("MACHINE1", "READY")), False, 19),
                               (("machine-in-state", ("MACHINE1", "FILLED")), True, 12)])
    text = problem_pddl(scn, s, 0, slot_of(scn, 0, "CLEAN-MACHINE-MACHINE1"))
    assert "(at 12 (machine-in-state MACHINE1 READY))" in text, text
    assert "(at 5 (not (machine-in-state MACHINE1 FILLED)))" in text, text


def test_due_promises_are_folded_into_init(scn):
    """Δ ≤ 0: the promised value is already due; it is written into :init, never as a TIL at
    0 or below."""
    s = replace(initial_state(scn), now=10)
    s = with_promises(scn, s, [(("machine-in-state", ("MACHINE1", "READY")), False, 10),
                               (("machine-in-state", ("MACHINE1", "IDLE")), True, 10)])
    facts, tils = promise_literals(scn, s, 0)
    assert tils == (), tils
    assert ("machine-in-state", ("MACHINE1", "READY")) in facts
    assert ("machine-in-state", ("MACHINE1", "IDLE")) not in facts
    text = problem_pddl(scn, s, 0, slot_of(scn, 0, "CLEAN-MACHINE-MACHINE1"))
    assert "(at 0" not in text and "(at -" not in text, text


def test_unreplicated_promises_are_not_seen_by_other_agents():
    scn = xenonite("dec2021", 2, 2)
    s = with_promises(scn, initial_state(scn),
                      [(("machine-in-state", ("MACHINE1", "READY")), False, 19)], agent=1)
    assert promise_literals(scn, s, 0)[1] == ()
    assert len(promise_literals(scn, s, 1)[1]) == 1


def test_start_machine_has_no_objective(scn):
    with pytest.raises(InputError, match="no objective.*fixed plan"):
        problem_pddl(scn, initial_state(scn), 0, slot_of(scn, 0, "START-MACHINE"))


def test_slot_of_another_agent_is_refused(scn):
    with pytest.raises(InputError, match="belongs to agent EVE"):
        problem_pddl(scn, initial_state(scn), 0, scn.agent_slots[1][0])
    with pytest.raises(InputError, match="out of range"):
        problem_pddl(scn, initial_state(scn), 5, 0)


def test_objective_is_grounded_with_the_slot(scn):
    slot = scn.slots[slot_of(scn, 1, "DELIVER-XENONITE")]
    got = to_pddl(objective(scn, slot))
    assert got == "(and (container-at C1 STORAGE-INPUT) (robot-at EVE BASE))", got


def test_numbers():
    assert [number(x) for x in (20.0, 2, Fraction(5001, 1000), 0.1, Fraction(-1, 4))] == \
        ["20", "2", "5.001", "0.1", "-0.25"]


def test_reader_renames_objects_that_clash_with_predicates(scn):
    """unified-planning's reader would read the constant READY as the predicate `ready`."""
    assert reader_renames(scn) == {"READY": "READY-OBJ"}
    assert rename_objects("(machine-in-state M READY) (ready R)", {"READY": "X"}) == \
        "(machine-in-state M X) (ready R)"
    assert names_of(scn)["ready-obj"] == "READY"
    assert names_of(scn)["wall-e"] == "WALL-E"


def test_up_problem_agrees_with_the_text(scn):
    s = replace(initial_state(scn), now=7)
    s = with_promises(scn, s, [(("machine-in-state", ("MACHINE1", "READY")), False, 19)])
    slot = slot_of(scn, 0, "CLEAN-MACHINE-MACHINE1")
    p = up_problem(scn, s, 0, slot, epsilon=0.001)
    assert p.epsilon == Fraction(1, 1000)
    assert p.kind.has_timed_effects() and p.kind.has_continuous_time(), p.kind
    (timing, effects), = p.timed_effects.items()
    assert timing.delay == 12 and str(effects[0].fluent) == "machine-in-state(machine1, ready-obj)"
    facts, _ = promise_literals(scn, s, 0)
    true = {str(f) for f, v in p.explicit_initial_values.items() if v.bool_constant_value()}
    assert len(true) == len(facts), (len(true), len(facts))
    assert {a.name for a in p.actions} == {a.name for a in scn.spec.actions}


def test_cached_domain_parse_equals_a_fresh_parse(scn):
    from unified_planning.io import PDDLReader

    from promisecheck.planning.pddl import planning_environment
    s = initial_state(scn)
    d, r = domain_pddl(scn), reader_renames(scn)
    for slot in (slot_of(scn, 0, "FILL-CONTAINER"), slot_of(scn, 1, "DELIVER-XENONITE")):
        p = problem_pddl(scn, s, scn.slots[slot].agent, slot)
        cached = read_pddl(d, p, None, r)
        fresh = PDDLReader(environment=planning_environment()).parse_problem_string(
            rename_objects(d, r), rename_objects(p, r))
        assert cached == fresh
