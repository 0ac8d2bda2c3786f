"""The Python definitions of Xenonite and the catalogue as they were before scenario files
(commit 4268c8a), frozen: tests/test_scenario_files.py shows the shipped files compile to the
same scenarios.  Nothing else imports this."""
from __future__ import annotations

from dataclasses import replace
from typing import Literal

from promisecheck.model.errors import InputError
from promisecheck.model.scenario import (
    ActionSpec,
    AgentSpec,
    EffectSpec,
    GoalClassSpec,
    Options,
    PlanSpec,
    PredicateSpec,
    PromiseSpec,
    Scenario,
    ScenarioSpec,
    compile_scenario,
)
from promisecheck.model.scenario import ConditionSpec as C

Configuration = Literal["apr2022", "dec2021"]
CONFIGURATIONS: tuple[str, ...] = ("apr2022", "dec2021")
ROBOT_NAMES = ("WALL-E", "EVE", "R2D2")
LOCATIONS = ("BASE", "CONTAINER-DEPOT", "REGOLITH-MINE1", "REGOLITH-MINE2", "MACHINE1-INPUT",
             "MACHINE1-OUTPUT", "MACHINE2-INPUT", "MACHINE2-OUTPUT", "STORAGE-INPUT")
SMALL = LOCATIONS[2:]
MINES = ("REGOLITH-MINE1", "REGOLITH-MINE2")
MACHINES = {"MACHINE1": ("MACHINE1-INPUT", "MACHINE1-OUTPUT", "REGOLITH", "PROCESSITE"),
            "MACHINE2": ("MACHINE2-INPUT", "MACHINE2-OUTPUT", "PROCESSITE", "XENONITE")}
LOOKAHEAD = {"apr2022": {"FILL-CONTAINER": 30, "DELIVER": 15, "START-MACHINE": 0,
                         "CLEAN-MACHINE": 25, "DELIVER-XENONITE": 25},
             "dec2021": {"FILL-CONTAINER": 30, "DELIVER": 10, "START-MACHINE": 0,
                         "CLEAN-MACHINE": 20, "DELIVER-XENONITE": 20}}


def _e(pred: str, *terms: str, pos: bool = True, start: bool = False) -> EffectSpec:
    return EffectSpec(pred, terms, pos, start)


def _predicates() -> tuple[PredicateSpec, ...]:
    local = {"self", "robot-carries", "robot-can-carry"}
    sig = {"self": ("robot",), "ready": ("robot",), "robot-at": ("robot", "location"),
           "robot-carries": ("robot", "container"), "robot-can-carry": ("robot",),
           "container-at": ("container", "location"),
           "container-filled": ("container", "material"),
           "container-can-be-filled": ("container",),
           "machine-in-state": ("machine", "machine-state"),
           "machine-for-material": ("machine", "material"),
           "machine-makes-material": ("machine", "material"),
           "location-is-mine": ("location",), "location-part-of-machine": ("location", "machine"),
           "location-is-machine": ("location",), "location-is-machine-input": ("location",),
           "location-is-machine-output": ("location",), "location-is-free": ("location",),
           "location-is-spacious": ("location",), "location-is-small": ("location",),
           "storage-is-full": ()}
    return tuple(PredicateSpec(n, t, n not in local) for n, t in sig.items())


def _moves(cfg: Configuration) -> list[ActionSpec]:
    move_d = 20 if cfg == "apr2022" else 10
    pddl = 20.0 if cfg == "apr2022" else 1.0
    p = (("?r", "robot"), ("?l1", "location"), ("?l2", "location"))
    s = "(self ?r)"
    return [
        ActionSpec("move", p, (C("start", s), C("start", "(location-is-small ?l1)"),
                               C("start", "(location-is-small ?l2)"), C("start", "(robot-at ?r ?l1)"),
                               C("start", "(location-is-free ?l2)")),
                   (_e("robot-at", "?r", "?l1", pos=False, start=True),
                    _e("location-is-free", "?l2", pos=False, start=True),
                    _e("robot-at", "?r", "?l2"), _e("location-is-free", "?l1")),
                   (move_d, move_d), pddl),
        ActionSpec("move-to-plaza", p, (C("start", s), C("start", "(location-is-small ?l1)"),
                                        C("start", "(location-is-spacious ?l2)"),
                                        C("start", "(robot-at ?r ?l1)")),
                   (_e("robot-at", "?r", "?l1", pos=False, start=True),
                    _e("robot-at", "?r", "?l2"), _e("location-is-free", "?l1")), (2, 2), pddl),
        ActionSpec("move-from-plaza", p, (C("start", s), C("start", "(location-is-spacious ?l1)"),
                                          C("start", "(location-is-small ?l2)"),
                                          C("start", "(robot-at ?r ?l1)"),
                                          C("start", "(location-is-free ?l2)")),
                   (_e("robot-at", "?r", "?l1", pos=False, start=True),
                    _e("robot-at", "?r", "?l2")), (2, 2), pddl),
        ActionSpec("move-plaza-plaza", p, (C("start", s), C("start", "(location-is-spacious ?l1)"),
                                           C("start", "(location-is-spacious ?l2)"),
                                           C("start", "(robot-at ?r ?l1)")),
                   (_e("robot-at", "?r", "?l1", pos=False, start=True),
                    _e("robot-at", "?r", "?l2")), (2, 2), pddl),
    ]


def _handling(cfg: Configuration) -> list[ActionSpec]:
    pddl = 2.0 if cfg == "apr2022" else 1.0
    r, c = ("?r", "robot"), ("?c", "container")
    s = C("start", "(self ?r)")
    acts = [
        ActionSpec("collect-regolith", (r, ("?mine", "location"), c),
                   (s, C("start", "(location-is-mine ?mine)"), C("all", "(robot-at ?r ?mine)"),
                    C("start", "(robot-carries ?r ?c)"), C("start", "(container-can-be-filled ?c)")),
                   (_e("container-can-be-filled", "?c", pos=False, start=True),
                    _e("container-filled", "?c", "REGOLITH")), (2, 2), pddl),
        ActionSpec("pick-container", (r, c),
                   (s, C("all", "(robot-at ?r CONTAINER-DEPOT)"), C("start", "(robot-can-carry ?r)"),
                    C("start", "(container-at ?c CONTAINER-DEPOT)")),
                   (_e("robot-can-carry", "?r", pos=False, start=True),
                    _e("container-at", "?c", "CONTAINER-DEPOT", pos=False, start=True),
                    _e("robot-carries", "?r", "?c")), (2, 2), pddl),
        ActionSpec("put-container", (r, c, ("?side", "location")),
                   (s, C("all", "(robot-at ?r ?side)"), C("start", "(robot-carries ?r ?c)")),
                   (_e("robot-carries", "?r", "?c", pos=False, start=True),
                    _e("robot-can-carry", "?r"), _e("container-at", "?c", "?side")), (2, 2), pddl),
    ]
    for mat, name in (("REGOLITH", "put-regolith"), ("PROCESSITE", "put-processite")):
        acts.append(ActionSpec(
            name, (r, ("?side", "location"), ("?machine", "machine"), c),
            (s, C("start", "(location-part-of-machine ?side ?machine)"),
             C("start", "(location-is-machine-input ?side)"),
             C("start", "(machine-in-state ?machine IDLE)"), C("all", "(robot-at ?r ?side)"),
             C("start", "(robot-carries ?r ?c)"), C("start", f"(container-filled ?c {mat})"),
             C("start", f"(machine-for-material ?machine {mat})")),
            (_e("container-filled", "?c", mat, pos=False, start=True),
             _e("machine-in-state", "?machine", "IDLE", pos=False, start=True),
             _e("container-can-be-filled", "?c"), _e("machine-in-state", "?machine", "FILLED")),
            (2, 2), pddl))
    for mat, name in (("PROCESSITE", "collect-processite"), ("XENONITE", "collect-xenonite")):
        acts.append(ActionSpec(
            name, (r, ("?machine", "machine"), ("?output", "location"), c),
            (s, C("start", "(location-is-machine-output ?output)"),
             C("start", "(machine-in-state ?machine READY)"), C("all", "(robot-at ?r ?output)"),
             C("start", "(robot-carries ?r ?c)"), C("start", "(container-can-be-filled ?c)"),
             C("start", f"(machine-makes-material ?machine {mat})")),
            (_e("container-can-be-filled", "?c", pos=False, start=True),
             _e("machine-in-state", "?machine", "READY", pos=False, start=True),
             _e("container-filled", "?c", mat), _e("machine-in-state", "?machine", "IDLE")),
            (2, 2), pddl))
    return acts


def _start_machine(cfg: Configuration) -> ActionSpec:
    """Apr-2022: 15 s, READY at the end.  Dec-2021: 2 s to OPERATING, then the machine timer
    turns it READY 15 s later (second t + 16 in the integer model)."""
    cond = (C("start", "(machine-in-state ?m FILLED)"),)
    off = _e("machine-in-state", "?m", "FILLED", pos=False, start=True)
    if cfg == "apr2022":
        return ActionSpec("start-machine", (("?m", "machine"),), cond,
                          (off, _e("machine-in-state", "?m", "READY")), (15, 15), 15.0)
    timer = ((16, _e("machine-in-state", "?m", "OPERATING", pos=False)),
             (16, _e("machine-in-state", "?m", "READY")))
    return ActionSpec("start-machine", (("?m", "machine"),), cond,
                      (off, _e("machine-in-state", "?m", "OPERATING")), (2, 2), 1.0,
                      timer_effects=timer)


def _approach(target: str, then: tuple[tuple[str, tuple[str, ...]], ...]) -> tuple[PlanSpec, ...]:
    """Plan library entries for 'go from ?start to target, then ...', one per kind of move."""
    return (PlanSpec(then, f"(= ?start {target})"),
            PlanSpec((("move", ("?r", "?start", target)),) + then,
                     f"(and (location-is-small ?start) (not (= ?start {target})))"),
            PlanSpec((("move-from-plaza", ("?r", "?start", target)),) + then,
                     "(location-is-spacious ?start)"))


def _goal_classes(cfg: Configuration) -> list[GoalClassSpec]:
    la = LOOKAHEAD[cfg]
    nsf = "(not (storage-is-full))"
    out = []
    for mine in MINES:
        out.append(GoalClassSpec(
            f"FILL-CONTAINER-{mine}", "FILL-CONTAINER",
            (("?r", "robot"), ("?base", "location"), ("?mine", "location"), ("?c", "container")),
            f"(and (robot-at ?r ?base) (robot-can-carry ?r) (container-at ?c CONTAINER-DEPOT) "
            f"(location-is-free ?mine) {nsf})",
            "(and (robot-at ?r ?mine) (robot-carries ?r ?c) (container-filled ?c REGOLITH))",
            la["FILL-CONTAINER"], ("?c",), (PromiseSpec("location-is-free", ("?mine",), True, 22),),
            (PlanSpec((("move-plaza-plaza", ("?r", "?base", "CONTAINER-DEPOT")),
                       ("pick-container", ("?r", "?c")),
                       ("move-from-plaza", ("?r", "CONTAINER-DEPOT", "?mine")),
                       ("collect-regolith", ("?r", "?mine", "?c")))),),
            constants=(("?base", "BASE"), ("?mine", mine))))
    start = ("?start", "location")
    for m, (inp, outp, needs, makes) in MACHINES.items():
        put = "put-regolith" if needs == "REGOLITH" else "put-processite"
        objective = ("(and (robot-at ?r BASE) (machine-in-state ?machine FILLED) "
                     "(container-can-be-filled ?c))" if cfg == "apr2022" else
                     "(and (robot-at ?r BASE) (machine-in-state ?machine FILLED))")
        out.append(GoalClassSpec(
            f"DELIVER-{m}", "DELIVER",
            (("?r", "robot"), ("?side", "location"), ("?machine", "machine"), ("?c", "container"),
             ("?material", "material"), start),
            "(and (robot-carries ?r ?c) (container-filled ?c ?material) (location-is-free ?side) "
            "(location-is-machine-input ?side) (location-part-of-machine ?side ?machine) "
            f"(machine-in-state ?machine IDLE) (machine-for-material ?machine ?material) {nsf})",
            objective, la["DELIVER"], ("?machine", "?side", "?c"),
            (PromiseSpec("location-is-free", ("?start",), False, 10),
             PromiseSpec("machine-in-state", ("?machine", "FILLED"), False, 12),
             PromiseSpec("machine-in-state", ("?machine", "IDLE"), True, 12)),
            _approach("?side", ((put, ("?r", "?side", "?machine", "?c")),
                                ("move-to-plaza", ("?r", "?side", "BASE")))),
            constants=(("?side", inp), ("?machine", m)), bindings="(robot-at ?r ?start)"))
        out.append(GoalClassSpec(
            f"START-MACHINE-{m}", "START-MACHINE",
            (("?r", "robot"), ("?side", "location"), ("?machine", "machine")),
            "(and (location-is-machine-input ?side) (location-part-of-machine ?side ?machine) "
            f"(machine-in-state ?machine FILLED) {nsf})",
            None, la["START-MACHINE"], ("?machine",),
            (PromiseSpec("machine-in-state", ("?machine", "READY"), False, 20, True),
             PromiseSpec("machine-in-state", ("?machine", "FILLED"), True, 5, True),
             PromiseSpec("machine-in-state", ("?machine", "OPERATING"), True, 5, True)),
            (PlanSpec((("start-machine", ("?machine",)),)),),
            constants=(("?machine", m),)))
        collect = "collect-processite" if makes == "PROCESSITE" else "collect-xenonite"
        out.append(GoalClassSpec(
            f"CLEAN-MACHINE-{m}", "CLEAN-MACHINE",
            (("?r", "robot"), ("?side", "location"), ("?machine", "machine"), ("?c", "container"),
             ("?mat", "material"), start),
            "(and (robot-carries ?r ?c) (container-can-be-filled ?c) (location-is-free ?side) "
            "(location-is-machine-output ?side) (location-part-of-machine ?side ?machine) "
            f"(machine-in-state ?machine READY) (machine-makes-material ?machine ?mat) {nsf})",
            "(and (robot-carries ?r ?c) (container-filled ?c ?mat) (robot-at ?r BASE))",
            la["CLEAN-MACHINE"], ("?side", "?c"),
            (PromiseSpec("location-is-free", ("?start",), False, 10),
             PromiseSpec("machine-in-state", ("?machine", "READY"), True, 12),
             PromiseSpec("machine-in-state", ("?machine", "IDLE"), False, 12)),
            _approach("?side", ((collect, ("?r", "?machine", "?side", "?c")),
                                ("move-to-plaza", ("?r", "?side", "BASE")))),
            constants=(("?side", outp), ("?machine", m)), bindings="(robot-at ?r ?start)"))
    out.append(GoalClassSpec(
        "DELIVER-XENONITE", "DELIVER-XENONITE", (("?r", "robot"), ("?c", "container"), start),
        f"(and (robot-carries ?r ?c) (container-filled ?c XENONITE) "
        f"(location-is-free STORAGE-INPUT) {nsf})",
        "(and (container-at ?c STORAGE-INPUT) (robot-at ?r BASE))",
        la["DELIVER-XENONITE"], ("?c",), (),
        _approach("STORAGE-INPUT", (("put-container", ("?r", "?c", "STORAGE-INPUT")),
                                    ("move-to-plaza", ("?r", "STORAGE-INPUT", "BASE")))),
        bindings="(robot-at ?r ?start)"))
    return out


def _facts(robots: tuple[str, ...], containers: tuple[str, ...]
           ) -> tuple[tuple, tuple]:
    shared = [("robot-at", (r, "BASE")) for r in robots]
    shared += [("container-at", (c, "CONTAINER-DEPOT")) for c in containers]
    shared += [("container-can-be-filled", (c,)) for c in containers]
    shared += [("machine-in-state", (m, "IDLE")) for m in MACHINES]
    shared += [("location-is-free", (loc,)) for loc in LOCATIONS if loc != "BASE"]
    static = [("location-is-mine", (m,)) for m in MINES]
    for m, (inp, outp, needs, makes) in MACHINES.items():
        static += [("machine-for-material", (m, needs)), ("machine-makes-material", (m, makes))]
        for side in (inp, outp):
            static += [("location-part-of-machine", (side, m)), ("location-is-machine", (side,))]
        static += [("location-is-machine-input", (inp,)), ("location-is-machine-output", (outp,))]
    static += [("location-is-spacious", (x,)) for x in ("BASE", "CONTAINER-DEPOT")]
    static += [("location-is-small", (x,)) for x in SMALL]
    return tuple(shared), tuple(static)


def xenonite_spec(configuration: str = "apr2022", robots: int = 3, containers: int = 5,
                  promises: bool = True, options: Options | None = None) -> ScenarioSpec:
    """The Xenonite scenario.  `promises=False` sets every lookahead to 0, which disables
    formulation from promises (the paper's baseline)."""
    if configuration not in CONFIGURATIONS:
        raise InputError(f"unknown configuration '{configuration}', expected one of "
                         f"{', '.join(CONFIGURATIONS)}", source="xenonite")
    if not 1 <= robots <= 9 or not 1 <= containers <= 20:
        raise InputError(f"robots must be 1..9 and containers 1..20, got {robots} and "
                         f"{containers}", source="xenonite")
    cfg: Configuration = configuration  # type: ignore[assignment]
    names = (ROBOT_NAMES + tuple(f"ROBOT{i}" for i in range(4, 10)))[:robots]
    conts = tuple(f"C{i}" for i in range(1, containers + 1))
    shared, static = _facts(names, conts)
    classes = _goal_classes(cfg)
    if not promises:
        classes = [replace(g, lookahead=0) for g in classes]
    if options is None:
        options = Options(replicate_promises=cfg == "apr2022",
                          promise_resources=cfg == "apr2022")
    agents = tuple(AgentSpec(n, n, (("self", (n,)), ("robot-can-carry", (n,)))) for n in names)
    objects = {"robot": names + ("ARNIE",), "container": conts, "location": LOCATIONS,
               "machine": tuple(MACHINES), "machine-state": ("IDLE", "FILLED", "OPERATING", "READY"),
               "material": ("REGOLITH", "PROCESSITE", "XENONITE", "BYPRODUCT")}
    end = ("(forall (?c - container) (and (container-at ?c STORAGE-INPUT) "
           "(container-filled ?c XENONITE)))")
    return ScenarioSpec(f"xenonite-{cfg}-{robots}r{containers}c" + ("" if promises else "-nopromises"),
                        objects, _predicates(), tuple(_moves(cfg) + _handling(cfg) + [_start_machine(cfg)]),
                        tuple(classes), agents, shared, static, end, options,
                        source=f"xenonite:{cfg}")


def _unused_xenonite(configuration: str = "apr2022", robots: int = 3, containers: int = 5,
             promises: bool = True, options: Options | None = None) -> Scenario:
    return compile_scenario(xenonite_spec(configuration, robots, containers, promises, options))
