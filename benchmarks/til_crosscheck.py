"""The TIL rule (Options.til_planning, docs/cx.md §9.3) against real temporal planners.

For each Xenonite goal class a planner expands, agent B (EVE) is about to plan a goal while
agent A (WALL-E) has a DISPATCHED goal of the same class whose negated promise contradicts a
literal B's plan needs, at several Δ = valid-at − now around the rule's deadline, plus a
control with a promise on a literal the plan does not need.  The rule's verdict (does
`choose_plan` with the option on give no plan?) is compared with each planner's answer on
B's planning problem (planning/solve.plan_goal, promises as TILs).  A planner's timeout
counts as "no plan", as it does for the CX (the goal fails planning).

    python benchmarks/til_crosscheck.py [--planners kairos,aries,tamer] [--timeout 5]
        [--configuration apr2022] [--json out.json]

Hand-made states: A's goal is given the formulation time that puts its promise at now + Δ,
which may lie after now (not reachable, but the planner's problem is the same as for a
promise made earlier with a larger offset).
"""
from __future__ import annotations

import argparse
import json
import time
from collections import Counter
from dataclasses import replace
from typing import Iterator

from promisecheck.model.executive import choose_plan, commit, initial_state
from promisecheck.model.scenario import Scenario
from promisecheck.model.state import Mode, State
from promisecheck.scenarios.xenonite import xenonite

A, B = 0, 1
NOW = 100


def slot_named(scn: Scenario, agent: int, name: str) -> int:
    return next(i for i in scn.agent_slots[agent] if scn.slots[i].name == name)


def world(scn: Scenario, shared_add: set, shared_del: set, local: dict[int, tuple[set, set]]
          ) -> State:
    """The initial state at NOW with facts changed: shared adds/deletes, per agent local
    (adds, deletes)."""
    s = initial_state(scn)
    agents = list(s.agents)
    for a, (add, dele) in local.items():
        agents[a] = replace(agents[a], local_facts=frozenset((agents[a].local_facts - dele) | add))
    return replace(s, now=NOW, shared_facts=frozenset((s.shared_facts - shared_del) | shared_add),
                   agents=tuple(agents))


def with_promiser(scn: Scenario, s: State, slot: int, template: int, delta: int) -> State:
    """A's goal `slot` DISPATCHED, formulated so that its promise `template` is due at
    now + delta."""
    g = commit(scn, s, A, slot)
    offset = scn.slots[slot].promises[template].offset
    g = replace(g, mode=Mode.DISPATCHED, formulated_at=s.now + delta - offset, dispatched_at=s.now,
                waiting_since=s.now)
    agents = list(s.agents)
    agents[A] = replace(agents[A], goal=g)
    return replace(s, agents=tuple(agents))


def carrying(robot: str, c: str, at: str, material: str | None) -> tuple[set, set, set, set]:
    """Shared adds/deletes and the robot's local adds/deletes: at `at`, carrying `c` (filled
    with `material`, or empty)."""
    add = {("robot-at", (robot, at))}
    dele = {("robot-at", (robot, "BASE")), ("container-at", (c, "CONTAINER-DEPOT"))}
    if material is not None:
        add.add(("container-filled", (c, material)))
        dele.add(("container-can-be-filled", (c,)))
    return add, dele, {("robot-carries", (robot, c))}, {("robot-can-carry", (robot,))}


def both_carrying(scn: Scenario, at_a: str, at_b: str, material: str | None,
                  machine_state: tuple[str, str] | None = None) -> State:
    a1, d1, la, lda = carrying("WALL-E", "C1", at_a, material)
    a2, d2, lb, ldb = carrying("EVE", "C2", at_b, material)
    add, dele = a1 | a2, d1 | d2
    if machine_state is not None:
        m, st = machine_state
        dele.add(("machine-in-state", (m, "IDLE")))
        add.add(("machine-in-state", (m, st)))
    return world(scn, add, dele, {A: (la, lda), B: (lb, ldb)})


def cases(scn: Scenario) -> Iterator[tuple[str, str, State, int]]:
    """(goal class, case label, state, B's slot)."""
    deltas = (0, 5, 19, 20, 21, 22, 23, 30)
    s0 = world(scn, set(), set(), {})
    fill = slot_named(scn, B, "FILL-CONTAINER-REGOLITH-MINE1(C2)")
    for d in deltas:
        yield "FILL-CONTAINER", f"mine1 not free at +{d}", with_promiser(
            scn, s0, slot_named(scn, A, "FILL-CONTAINER-REGOLITH-MINE1(C1)"), 0, d), fill
    yield "FILL-CONTAINER", "control: mine2 not free at +5", with_promiser(
        scn, s0, slot_named(scn, A, "FILL-CONTAINER-REGOLITH-MINE2(C1)"), 0, 5), fill
    s1 = both_carrying(scn, "REGOLITH-MINE2", "REGOLITH-MINE1", "REGOLITH")
    dm1 = slot_named(scn, B, "DELIVER-MACHINE1(C2,REGOLITH,REGOLITH-MINE1)")
    a_dm1 = slot_named(scn, A, "DELIVER-MACHINE1(C1,REGOLITH,REGOLITH-MINE2)")
    for d in deltas:
        yield "DELIVER", f"M1 not IDLE at +{d}", with_promiser(scn, s1, a_dm1, 2, d), dm1
    a_dm2 = slot_named(scn, A, "DELIVER-MACHINE2(C1,PROCESSITE,REGOLITH-MINE2)")
    yield "DELIVER", "control: M2 not IDLE at +5", with_promiser(scn, s1, a_dm2, 2, 5), dm1
    s2 = both_carrying(scn, "BASE", "BASE", None, ("MACHINE1", "READY"))
    cm1 = slot_named(scn, B, "CLEAN-MACHINE-MACHINE1(C2,PROCESSITE,BASE)")
    a_cm1 = slot_named(scn, A, "CLEAN-MACHINE-MACHINE1(C1,PROCESSITE,BASE)")
    for d in deltas:
        yield "CLEAN-MACHINE", f"M1 not READY at +{d}", with_promiser(scn, s2, a_cm1, 1, d), cm1
    a_cm2 = slot_named(scn, A, "CLEAN-MACHINE-MACHINE2(C1,XENONITE,BASE)")
    yield "CLEAN-MACHINE", "control: M2 not READY at +5", with_promiser(scn, s2, a_cm2, 1, 5), cm1
    s3 = both_carrying(scn, "BASE", "BASE", "XENONITE")
    dx = slot_named(scn, B, "DELIVER-XENONITE(C2,BASE)")
    a_fill = slot_named(scn, A, "FILL-CONTAINER-REGOLITH-MINE1(C1)")
    yield "DELIVER-XENONITE", "control: mine1 not free at +5", with_promiser(
        scn, s3, a_fill, 0, 5), dx


def rule_fails(scn: Scenario, s: State, slot: int) -> bool:
    """The rule's verdict: with the option on, the plan library gives no plan."""
    return choose_plan(scn, s, B, scn.slots[slot]) < 0


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--planners", default="kairos,aries,tamer")
    ap.add_argument("--timeout", type=float, default=5.0)
    ap.add_argument("--configuration", default="apr2022")
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    from promisecheck.planning.solve import plan_goal
    from promisecheck.planning.worker import PlannerProcess
    scn = xenonite(args.configuration, robots=2, containers=2).with_options(til_planning=True)
    rows, agree = [], Counter()
    all_cases = list(cases(scn))
    for planner in args.planners.split(","):
        proc = PlannerProcess()
        try:
            for cls, label, s, slot in all_cases:
                rule = rule_fails(scn, s, slot)
                t0 = time.monotonic()
                res = plan_goal(scn, s, B, slot, planner, args.timeout, process=proc)
                found = res.status == "plan"
                same = rule == (not found)
                agree[(cls, planner, same)] += 1
                rows.append({"class": cls, "case": label, "planner": planner,
                             "rule": "fails" if rule else "plans", "status": res.status,
                             "seconds": round(time.monotonic() - t0, 2), "agree": same})
                print(f"{planner:7} {cls:17} {label:32} rule={'fails' if rule else 'plans':5} "
                      f"planner={res.status:22} {'ok' if same else 'DISAGREE'}", flush=True)
        finally:
            proc.close()
    print("\nagreement per goal class and planner (agree/total):")
    for cls in dict.fromkeys(c for c, *_ in all_cases):
        cells = [f"{p} {agree[(cls, p, True)]}/{agree[(cls, p, True)] + agree[(cls, p, False)]}"
                 for p in args.planners.split(",")]
        print(f"  {cls:17} " + "  ".join(cells))
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=1)


if __name__ == "__main__":
    main()
