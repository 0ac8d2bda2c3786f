"""The scenario description: domain, goal operators, agents, configuration, and its grounding.

A `ScenarioSpec` is what a user writes (names, formulas as PDDL text).  `Scenario` is the same
thing compiled once: formulas parsed and grounded, goal operators instantiated into *slots*
(one per agent and grounding that can ever be formulated), static facts folded away.  The
executive (model/executive.py) and the z3 encoding (encodings/) both run a `Scenario`.
"""
from __future__ import annotations

import itertools
from dataclasses import dataclass, field
from typing import Literal, Mapping, Sequence

from promisecheck.model.errors import InputError
from promisecheck.model.formula import (
    And,
    Atom,
    Formula,
    GAnd,
    GAtom,
    GNode,
    ground,
    holds,
    parse_formula,
)
from promisecheck.model.formula import atoms as gatoms

SemanticsName = Literal["cx", "paper"]
LockProtocol = Literal["per-mutex", "atomic"]
PromiseExpiry = Literal["by-promiser", "global"]
When = Literal["start", "all", "end"]


# --------------------------------------------------------------------------------------------
# What a user writes
# --------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class PredicateSpec:
    """A predicate: argument types, and whether the shared world model replicates it."""
    name: str
    types: tuple[str, ...]
    replicated: bool = True


@dataclass(frozen=True)
class EffectSpec:
    """One effect literal of a durative action; `at_start` only matters for PDDL export."""
    pred: str
    terms: tuple[str, ...]
    positive: bool
    at_start: bool = False


@dataclass(frozen=True)
class ConditionSpec:
    """One condition of a durative action (PDDL text) with its temporal qualifier."""
    when: When
    formula: str


@dataclass(frozen=True)
class ActionSpec:
    """A durative action.  The CX evaluates all conditions together when it selects the action
    and applies all effects together when the action ends (docs/cx.md §7.3)."""
    name: str
    params: tuple[tuple[str, str], ...]
    conditions: tuple[ConditionSpec, ...]
    effects: tuple[EffectSpec, ...]
    duration: tuple[int, int]          # simulated duration bounds [min, max], whole seconds
    pddl_duration: float = 1.0         # the duration the planner sees
    may_fail: bool = False             # failure injection: the action can end FAILED
    pending_timeout: int | None = None  # overrides the scenario's pending timeout
    timer_effects: tuple[tuple[int, EffectSpec], ...] = ()  # (delay after end, effect)


@dataclass(frozen=True)
class PromiseSpec:
    """A promise a goal class makes: literal, sign, offset from the anchor, do-not-invalidate."""
    pred: str
    terms: tuple[str, ...]
    negated: bool
    offset: int
    dni: bool = False


@dataclass(frozen=True)
class PlanSpec:
    """One entry of the plan library: applicable `when` (PDDL text over the goal's params, or
    None for always), and the action sequence over the goal's parameters."""
    steps: tuple[tuple[str, tuple[str, ...]], ...]
    when: str | None = None


@dataclass(frozen=True)
class GoalClassSpec:
    """A goal operator (the CX's goal class instance).

    `constants` fix parameters; `robot_param` is bound to the formulating agent's robot;
    `bindings` are real-fact conditions (never promised) that bind extra parameters at
    formulation, e.g. ``(robot-at ?r ?start)``.
    """
    name: str
    family: str
    params: tuple[tuple[str, str], ...]
    precondition: str
    objective: str | None
    lookahead: int
    resources: tuple[str, ...]
    promises: tuple[PromiseSpec, ...]
    plans: tuple[PlanSpec, ...]
    constants: tuple[tuple[str, str], ...] = ()
    robot_param: str | None = "?r"
    bindings: str | None = None
    priority: float = 10.0


@dataclass(frozen=True)
class AgentSpec:
    name: str
    robot: str | None
    local_facts: tuple[Atom, ...] = ()
    may_stall: bool = False


@dataclass(frozen=True)
class Options:
    """Configuration switches of the executive.  The defaults are the CX (April 2022).

    `locks="atomic"` and `promise_expiry="global"` are the older abstractions
    (docs/semantics.md).  `latency` δ lets each per-mutex lock answer arrive 0..δ seconds
    after its request (0: in the same second, the checking default).  The last five are
    *planted bugs*: deliberately wrong executives used by the catalogue to show that each
    property check can fail.
    """
    semantics: SemanticsName = "cx"
    use_promises: bool = True
    replicate_promises: bool = True
    promise_resources: bool = True      # PROMISE-r twins and the delayed handover (Apr-2022)
    pending_timeout: int | None = None  # seconds an action may wait for its precondition
    reformulate_after: int = 1          # MAINTAIN frequency: strictly more than this many s
    locks: LockProtocol = "per-mutex"   # one request and answer per mutex (CX) | all at once
    promise_expiry: PromiseExpiry = "by-promiser"  # only the promiser removes its promises (CX)
    til_planning: bool = False          # plans a promise's TIL breaks fail planning (cx.md §9.3)
    latency: int = 0                    # s an asynchronous answer may be late (docs/semantics.md)
    bug_promises_at_formulation: bool = False
    bug_keep_locks_on_failure: bool = False
    bug_keep_promises_on_failure: bool = False
    bug_reject_to_formulated: bool = False
    bug_take_delayed_resource: bool = False


@dataclass(frozen=True)
class ScenarioSpec:
    name: str
    objects: Mapping[str, tuple[str, ...]]
    predicates: tuple[PredicateSpec, ...]
    actions: tuple[ActionSpec, ...]
    goal_classes: tuple[GoalClassSpec, ...]
    agents: tuple[AgentSpec, ...]
    shared_facts: tuple[Atom, ...]
    static_facts: tuple[Atom, ...]
    end_condition: str
    options: Options = field(default_factory=Options)
    horizon: int = 4000
    source: str = "<scenario>"
    planner_prune: tuple[str, ...] = ()   # actions the executive deletes from planner plans


# --------------------------------------------------------------------------------------------
# What the executive and the encoding run
# --------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class GroundAction:
    """An action schema applied to objects."""
    name: str
    args: tuple[str, ...]

    def __str__(self) -> str:
        return f"({self.name} {' '.join(self.args)})" if self.args else f"({self.name})"


@dataclass(frozen=True)
class ActionInstance:
    """A ground action with its condition and effects resolved."""
    action: GroundAction
    condition: GNode
    adds: frozenset[Atom]
    deletes: frozenset[Atom]
    duration: tuple[int, int]
    may_fail: bool
    pending_timeout: int | None
    timer_effects: tuple[tuple[int, Atom, bool], ...]


@dataclass(frozen=True)
class PromiseTemplate:
    atom: Atom
    negated: bool
    offset: int
    dni: bool


@dataclass(frozen=True)
class Plan:
    when: GNode | None
    actions: tuple[ActionInstance, ...]
    til_needs: tuple[tuple[Atom, bool, int], ...] = ()  # model/til.py (til_planning only)


@dataclass(frozen=True)
class Slot:
    """One goal an agent can formulate: a goal class with every parameter bound."""
    index: int
    agent: int
    cls: str
    family: str
    args: tuple[tuple[str, str], ...]
    precondition: GNode
    binding: GNode | None
    lookahead: int
    resources: tuple[str, ...]
    promises: tuple[PromiseTemplate, ...]
    plans: tuple[Plan, ...]
    label: str = ""

    @property
    def name(self) -> str:
        return self.label or self.cls


@dataclass(frozen=True)
class Scenario:
    """A compiled scenario.  Everything the executive and the encoding read is here."""
    spec: ScenarioSpec
    agents: tuple[str, ...]
    robots: tuple[str | None, ...]
    slots: tuple[Slot, ...]
    agent_slots: tuple[tuple[int, ...], ...]
    static: frozenset[Atom]
    agent_static: tuple[frozenset[Atom], ...]
    shared_preds: frozenset[str]
    local_preds: frozenset[str]
    init_shared: frozenset[Atom]
    init_local: tuple[frozenset[Atom], ...]
    end_condition: GNode
    resources: tuple[str, ...]
    lookaheads: tuple[int, ...]

    @property
    def options(self) -> Options:
        return self.spec.options

    @property
    def name(self) -> str:
        return self.spec.name

    def with_options(self, **changes: object) -> "Scenario":
        """The same scenario compiled with some options changed."""
        from dataclasses import replace
        return compile_scenario(replace(self.spec, options=replace(self.spec.options, **changes)))


def promise_token(resource: str) -> str:
    """The name of the promise resource twin of `resource` (the code's `PROMISE-r`)."""
    return "PROMISE-" + resource


def is_promise_token(resource: str) -> bool:
    return resource.startswith("PROMISE-")


def base_of(token: str) -> str:
    return token[len("PROMISE-"):]


# --------------------------------------------------------------------------------------------
# Compilation
# --------------------------------------------------------------------------------------------

def _parse(text: str, spec: ScenarioSpec, what: str) -> Formula:
    return parse_formula(text, source=f"{spec.source} ({what})")


def _term(term: str, binding: Mapping[str, str], where: str) -> str:
    if term.startswith("?"):
        if term not in binding:
            raise InputError(f"{where}: unbound variable {term}")
        return binding[term]
    return term


def _dynamic_preds(spec: ScenarioSpec) -> frozenset[str]:
    """Predicates that some action, timer or promise can change; all others are static."""
    names = {e.pred for a in spec.actions for e in a.effects}
    names |= {e.pred for a in spec.actions for _, e in a.timer_effects}
    names |= {p.pred for g in spec.goal_classes for p in g.promises}
    return frozenset(names)


def _check_durations(spec: ScenarioSpec) -> None:
    for a in spec.actions:
        lo, hi = a.duration
        if lo < 0 or hi < lo:
            raise InputError(f"action {a.name}: duration bounds must satisfy 0 <= min <= max, "
                             f"got [{lo}, {hi}]", source=spec.source)
        if a.pending_timeout is not None and a.pending_timeout < 0:
            raise InputError(f"action {a.name}: pending timeout must be >= 0", source=spec.source)
    t = spec.options.pending_timeout
    if t is not None and t < 0:
        raise InputError(f"pending timeout must be >= 0, got {t}", source=spec.source)
    d = spec.options.latency
    if isinstance(d, bool) or not isinstance(d, int) or d < 0:
        raise InputError(f"latency must be a whole number of seconds >= 0, got {d!r}",
                         source=spec.source)
    for g in spec.goal_classes:
        if g.lookahead < 0:
            raise InputError(f"goal class {g.name}: lookahead must be >= 0", source=spec.source)


def _instantiate_action(spec: ScenarioSpec, name: str, args: tuple[str, ...],
                        objects: Mapping[str, Sequence[str]]) -> ActionInstance:
    by_name = {a.name: a for a in spec.actions}
    if name not in by_name:
        raise InputError(f"plan uses unknown action '{name}'", source=spec.source)
    a = by_name[name]
    if len(args) != len(a.params):
        raise InputError(f"action {name} takes {len(a.params)} arguments, got {len(args)}",
                         source=spec.source)
    binding = {p: v for (p, _), v in zip(a.params, args)}
    conds = [ground(_parse(c.formula, spec, f"action {name}"), objects, binding)
             for c in a.conditions]
    adds = frozenset((e.pred, tuple(_term(t, binding, name) for t in e.terms))
                     for e in a.effects if e.positive)
    dels = frozenset((e.pred, tuple(_term(t, binding, name) for t in e.terms))
                     for e in a.effects if not e.positive) - adds
    timers = tuple((d, (e.pred, tuple(_term(t, binding, name) for t in e.terms)), e.positive)
                   for d, e in a.timer_effects)
    timeout = a.pending_timeout if a.pending_timeout is not None else spec.options.pending_timeout
    return ActionInstance(GroundAction(name, args), GAnd(tuple(conds)), adds, dels, a.duration,
                          a.may_fail, timeout, timers)


def _static_false(pre: GNode, static_preds: frozenset[str], facts: frozenset[Atom]) -> bool:
    """True when a top-level conjunct over static, never-promised predicates is false: such a
    grounding can never be formulated under either semantics, so it gets no slot."""
    if not isinstance(pre, GAnd):
        return False
    for child in pre.children:
        if isinstance(child, GAtom) and child.atom[0] in static_preds:
            if child.atom not in facts:
                return True
    return False


def _groundings(spec: ScenarioSpec, g: GoalClassSpec, robot: str | None
                ) -> list[dict[str, str]]:
    fixed = dict(g.constants)
    if g.robot_param is not None:
        if robot is None:
            return []
        fixed[g.robot_param] = robot
    free = [(p, t) for p, t in g.params if p not in fixed]
    for p, t in free:
        if t not in spec.objects:
            raise InputError(f"goal class {g.name}: parameter {p} has unknown type '{t}'",
                             source=spec.source)
    out = []
    for values in itertools.product(*(spec.objects[t] for _, t in free)):
        b = dict(fixed)
        b.update({p: v for (p, _), v in zip(free, values)})
        out.append(b)
    return out


def compile_scenario(spec: ScenarioSpec) -> Scenario:
    """Parse, ground and index a scenario; raise InputError on anything malformed."""
    _check_durations(spec)
    objects = {t: list(v) for t, v in spec.objects.items()}
    objects.setdefault("object", sorted({o for v in spec.objects.values() for o in v}))
    preds = {p.name: p for p in spec.predicates}
    dynamic = _dynamic_preds(spec)
    static_preds = frozenset(preds) - dynamic
    local_preds = frozenset(p.name for p in spec.predicates if not p.replicated) & dynamic
    shared_preds = frozenset(preds) - local_preds - static_preds
    for atom in (*spec.shared_facts, *spec.static_facts):
        if atom[0] not in preds:
            raise InputError(f"initial fact uses unknown predicate '{atom[0]}'", source=spec.source)
    static = frozenset(a for a in (*spec.static_facts, *spec.shared_facts) if a[0] in static_preds)
    init_shared = frozenset(a for a in spec.shared_facts if a[0] in shared_preds)
    agent_static, init_local = [], []
    for ag in spec.agents:
        agent_static.append(static | {a for a in ag.local_facts if a[0] in static_preds})
        init_local.append(frozenset(a for a in ag.local_facts if a[0] in local_preds))
    slots: list[Slot] = []
    agent_slots: list[tuple[int, ...]] = []
    for ai, ag in enumerate(spec.agents):
        mine: list[int] = []
        for g in spec.goal_classes:
            for b in _groundings(spec, g, ag.robot):
                slot = _make_slot(spec, g, b, ai, len(slots), objects, static_preds,
                                  agent_static[ai])
                if slot is not None:
                    mine.append(slot.index)
                    slots.append(slot)
        agent_slots.append(tuple(mine))
    resources = sorted({r for s in slots for r in s.resources})
    if spec.options.promise_resources:
        resources = sorted(set(resources) | {promise_token(r) for r in resources})
    end = ground(_parse(spec.end_condition, spec, "end condition"), objects, {})
    return Scenario(spec, tuple(a.name for a in spec.agents), tuple(a.robot for a in spec.agents),
                    tuple(slots), tuple(agent_slots), static, tuple(agent_static), shared_preds,
                    local_preds, init_shared, tuple(init_local), end, tuple(resources),
                    tuple(sorted({g.lookahead for g in spec.goal_classes})))


def _make_slot(spec: ScenarioSpec, g: GoalClassSpec, b: dict[str, str], agent: int, index: int,
               objects: Mapping[str, Sequence[str]], static_preds: frozenset[str],
               static: frozenset[Atom]) -> Slot | None:
    pre = ground(_parse(g.precondition, spec, f"goal class {g.name}"), objects, b)
    if not isinstance(pre, GAnd):
        pre = GAnd((pre,))   # the CX wraps a top-level atom in a conjunction (§5.1)
    if _static_false(pre, static_preds, static):
        return None
    binding = None
    if g.bindings:
        binding = ground(_parse(g.bindings, spec, f"goal class {g.name} bindings"), objects, b)
        if _static_false(binding if isinstance(binding, GAnd) else GAnd((binding,)),
                         static_preds, static):
            return None
    where = f"goal class {g.name}"
    resources = tuple(dict.fromkeys(_term(r, b, where) for r in g.resources))
    promises = tuple(PromiseTemplate((p.pred, tuple(_term(t, b, where) for t in p.terms)),
                                     p.negated, p.offset, p.dni) for p in g.promises)
    plans = []
    for ps in g.plans:
        when = None if ps.when is None else ground(_parse(ps.when, spec, where), objects, b)
        acts = tuple(_instantiate_action(spec, n, tuple(_term(t, b, where) for t in args), objects)
                     for n, args in ps.steps)
        if when is not None and _static_false(when if isinstance(when, GAnd) else GAnd((when,)),
                                              static_preds, static):
            continue
        plans.append(Plan(when, acts, _til_needs(spec, g, acts, objects)))
    args = tuple(sorted(b.items(), key=lambda kv: [p for p, _ in g.params].index(kv[0])
                        if kv[0] in [p for p, _ in g.params] else 99))
    shown = [v for k, v in args if k not in dict(g.constants) and k != g.robot_param]
    label = f"{g.name}({','.join(shown)})" if shown else g.name
    return Slot(index, agent, g.name, g.family, args, pre, binding, g.lookahead, resources,
                promises, tuple(plans), label)


def _til_needs(spec: ScenarioSpec, g: GoalClassSpec, acts: tuple[ActionInstance, ...],
               objects: Mapping[str, Sequence[str]]) -> tuple[tuple[Atom, bool, int], ...]:
    """The plan's TIL needs (model/til.py), only with `til_planning` and only for a class a
    planner expands (one with an objective; a fixed plan such as START-MACHINE's is no
    planner call, so TILs cannot break it)."""
    if not spec.options.til_planning or g.objective is None:
        return ()
    from promisecheck.model.til import plan_needs
    return plan_needs(acts, {a.name: a for a in spec.actions}, objects)


def instantiate_action(scn: Scenario, name: str, args: Sequence[str]) -> ActionInstance:
    """A ground action of the scenario's domain (for plans that come from a planner)."""
    spec = scn.spec
    objects = {t: list(v) for t, v in spec.objects.items()}
    objects.setdefault("object", sorted({o for v in spec.objects.values() for o in v}))
    return _instantiate_action(spec, name, tuple(args), objects)


def static_holds(scn: Scenario, agent: int, g: GNode, facts: frozenset[Atom]) -> bool:
    """`g` in the agent's view: its dynamic facts plus the static facts."""
    return holds(g, facts | scn.agent_static[agent])


__all__ = [n for n in dir() if not n.startswith("_")] + ["gatoms", "And"]
