"""Hypothesis strategies for small random scenarios and their reachable states.

`scenario_specs()` draws a `ScenarioSpec` that compiles and that the z3 encoding covers, built
valid by construction (no `assume`, no filtering) so that shrinking stays good: every list is
drawn with its smallest legal size first and every choice puts the simplest option first, so
a shrunk counterexample has one agent, one goal class, one atom and a one-action plan unless
the failure needs more.  `scenarios()` compiles them; `reachable_states()` walks the
executive.  `describe_spec()` prints a spec in a few readable lines, and the strategies
`note()` it, so a failing test shows the scenario it failed on.

This module imports Hypothesis, which is in the `test` extra (`pip install
'promisecheck[test]'`); the rest of the toolkit does not need it.  docs/testing.md shows how to
test your own executive or scenarios with these strategies.
"""
from __future__ import annotations

import itertools
from dataclasses import dataclass, replace
from typing import Iterator, Sequence

from hypothesis import note
from hypothesis import strategies as st
from hypothesis.strategies import DrawFn, SearchStrategy

from promisecheck.model.executive import initial_state, successors
from promisecheck.model.formula import Atom, ground, holds, parse_formula
from promisecheck.model.scenario import (
    ActionSpec,
    AgentSpec,
    ConditionSpec,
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
from promisecheck.model.state import State, Step

PRED_NAMES = ("p", "q", "s", "t", "u", "v")
ITEMS = ("X", "Y")
MAX_TIME = 20
"""Every duration, offset, lookahead, timeout and the horizon stay at or below this: the
encoding's times are bit-vectors, and small times keep counterexamples readable."""


@dataclass(frozen=True)
class Atoms:
    """The atoms a random scenario talks about: shared (replicated) ones can be promised,
    local ones live in each agent's own fact base."""
    predicates: tuple[PredicateSpec, ...]
    items: tuple[str, ...]
    shared: tuple[Atom, ...]
    local: tuple[Atom, ...]

    @property
    def all(self) -> tuple[Atom, ...]:
        return self.shared + self.local


def atom_text(atom: Atom) -> str:
    """An atom as PDDL text: ``(p)`` or ``(p X)``."""
    return "(" + " ".join((atom[0],) + tuple(atom[1])) + ")"


def literal_text(atom: Atom, negated: bool) -> str:
    return f"(not {atom_text(atom)})" if negated else atom_text(atom)


# --------------------------------------------------------------------------------------------
# Building blocks
# --------------------------------------------------------------------------------------------

@st.composite
def atom_sets(draw: DrawFn, max_atoms: int = 4) -> Atoms:
    """1..max_atoms predicates, each 0-ary or unary over the items X, Y; 0-ary, replicated
    and a single item come first.  The first predicate is always replicated, so there is a
    shared atom to promise and to end on."""
    n = draw(st.integers(1, min(max_atoms, len(PRED_NAMES))))
    items = ITEMS[:draw(st.integers(1, len(ITEMS)))]
    preds, shared, local = [], [], []
    for i, name in enumerate(PRED_NAMES[:n]):
        unary = draw(st.booleans())
        replicated = i == 0 or draw(st.sampled_from([True, False]))
        preds.append(PredicateSpec(name, ("item",) if unary else (), replicated))
        mine = [(name, (x,)) for x in items] if unary else [(name, ())]
        (shared if replicated else local).extend(mine)
    return Atoms(tuple(preds), items, tuple(shared), tuple(local))


def literals(atoms: Sequence[Atom]) -> SearchStrategy[str]:
    """A positive or negated atom (positive first)."""
    return st.builds(literal_text, st.sampled_from(list(atoms)), st.booleans())


@st.composite
def formulas(draw: DrawFn, atoms: Sequence[Atom], depth: int = 2) -> str:
    """A PDDL formula over `atoms` with and/or/not, at most `depth` connectives deep; a
    literal is the simplest (first) and most frequent choice."""
    kind = draw(st.sampled_from(["literal", "literal", "and", "or"])) if depth > 0 else "literal"
    if kind == "literal":
        return draw(literals(atoms))
    kids = draw(st.lists(formulas(atoms, depth - 1), min_size=1, max_size=2, unique=True))
    text = f"({kind} {' '.join(kids)})"
    return f"(not {text})" if draw(st.booleans()) else text


def small_times(lo: int = 0, hi: int = 10) -> SearchStrategy[int]:
    return st.integers(lo, min(hi, MAX_TIME))


def timeouts() -> SearchStrategy[int | None]:
    """No timeout first, else a few seconds."""
    return st.none() | small_times(0, 6)


@st.composite
def action_specs(draw: DrawFn, name: str, atoms: Atoms) -> ActionSpec:
    """A parameterless durative action: conditions at start/over all/at end, effects on
    any atoms, duration bounds lo <= hi, optional failure injection and own timeout."""
    conds = draw(st.lists(st.tuples(st.sampled_from(["start", "all", "end"]),
                                    formulas(atoms.all, 1)), max_size=2))
    effects = draw(st.lists(st.tuples(st.sampled_from(list(atoms.all)),
                                      st.sampled_from([True, False])), max_size=3,
                            unique_by=lambda e: e[0]))
    lo = draw(small_times(0, 3))
    hi = lo + draw(small_times(0, 2))
    return ActionSpec(name, (), tuple(ConditionSpec(w, f) for w, f in conds),
                      tuple(EffectSpec(p, args, pos) for (p, args), pos in effects),
                      (lo, hi), float(max(1, lo)), may_fail=draw(st.booleans()),
                      pending_timeout=draw(timeouts()))


@st.composite
def promise_specs(draw: DrawFn, atoms: Atoms, honest: Sequence[tuple[Atom, bool]] = ()
                  ) -> PromiseSpec:
    """A promise on a shared atom: positive or negated, an offset from its anchor, and
    do-not-invalidate (kept after its goal ends, under cx semantics).  `honest` literals
    (what the goal's plan achieves) come first, so most promises are about the goal's effect;
    any shared literal may be promised, as a wrong promise is a scenario worth checking."""
    every = [(a, neg) for a in atoms.shared for neg in (False, True)]
    (pred, args), negated = draw(st.sampled_from(list(honest) + every))
    return PromiseSpec(pred, args, negated, draw(small_times(0, 10)), dni=draw(st.booleans()))


def achieved(plan: PlanSpec, actions: Sequence[ActionSpec], atoms: Atoms
             ) -> list[tuple[Atom, bool]]:
    """The shared literals a plan leaves in effect: the last effect on each atom (adds win
    within one action), as (atom, negated)."""
    by_name = {a.name: a for a in actions}
    last: dict[Atom, bool] = {}
    for name, _ in plan.steps:
        effects = by_name[name].effects
        for e in sorted(effects, key=lambda e: e.positive):
            last[(e.pred, e.terms)] = not e.positive
    return [(a, neg) for a, neg in last.items() if a in atoms.shared]


@st.composite
def plan_specs(draw: DrawFn, actions: Sequence[str], atoms: Atoms, max_plan: int) -> PlanSpec:
    """A plan-library entry over existing actions, applicable always (first) or when a
    literal holds."""
    steps = draw(st.lists(st.sampled_from(list(actions)), min_size=1, max_size=max_plan))
    when = draw(st.none() | literals(atoms.all))
    return PlanSpec(tuple((a, ()) for a in steps), when)


def owner_pred(goal_class: str) -> str:
    """The static predicate saying which robots may formulate a goal class."""
    return f"may-{goal_class.lower()}"


@st.composite
def goal_class_specs(draw: DrawFn, name: str, atoms: Atoms, actions: Sequence[ActionSpec],
                     resources: Sequence[str], max_plan: int,
                     after: GoalClassSpec | None = None, handover: bool = False
                     ) -> GoalClassSpec:
    """A goal operator bound to the formulating robot: a random precondition behind the
    static owner test, optional objective, lookahead, resources, promises, plans.

    With `after` (an earlier class that makes promises), the precondition starts with the
    literal of its first promise, its lookahead reaches that promise's offset, and it may
    share its first resource, so that goals are formulated from promises and resources are
    handed over.  With `handover`, a class without `after` makes a promise and needs a
    resource, and one with `after` shares its resource."""
    starter = handover and after is None
    res = draw(st.lists(st.sampled_from(list(resources)), min_size=int(starter), max_size=2,
                        unique=True))
    if after is None:
        pre, lookahead = draw(formulas(atoms.all)), draw(small_times(0, 10))
    else:
        p = after.promises[0]
        rest = draw(st.none() | formulas(atoms.all))
        pre = literal_text((p.pred, p.terms), p.negated) + ("" if rest is None else f" {rest}")
        lookahead = p.offset + 1 + draw(small_times(0, 5))
        if after.resources and (handover or draw(st.booleans())):
            res = [after.resources[0]] + [r for r in res if r != after.resources[0]]
    objective = draw(st.none() | formulas(atoms.all, 1))
    plans = draw(st.lists(plan_specs([a.name for a in actions], atoms, max_plan), min_size=1,
                          max_size=2))
    honest = achieved(plans[0], actions, atoms)
    promises = draw(st.lists(promise_specs(atoms, honest), min_size=int(starter), max_size=2))
    return GoalClassSpec(
        name, name, (("?r", "robot"),), f"(and ({owner_pred(name)} ?r) {pre})", objective,
        lookahead, tuple(res), tuple(promises), tuple(plans))


@st.composite
def options(draw: DrawFn) -> Options:
    """Both semantics, promises on/off, replication, PROMISE-r resources, pending timeout,
    MAINTAIN frequency, lock protocol, promise expiry, TIL planning, latency; never a
    planted bug.  The CX defaults (latency 0 for checking) come first."""
    return Options(semantics=draw(st.sampled_from(["cx", "paper"])),
                   use_promises=draw(st.sampled_from([True, True, True, False])),
                   replicate_promises=draw(st.sampled_from([True, False])),
                   promise_resources=draw(st.sampled_from([True, False])),
                   pending_timeout=draw(timeouts()),
                   reformulate_after=draw(st.sampled_from([1, 0, 2])),
                   locks=draw(st.sampled_from(["per-mutex", "atomic"])),
                   promise_expiry=draw(st.sampled_from(["by-promiser", "global"])),
                   til_planning=draw(st.sampled_from([False, True])),
                   latency=draw(st.sampled_from([0, 0, 1, 2])))


# --------------------------------------------------------------------------------------------
# Scenarios
# --------------------------------------------------------------------------------------------

@st.composite
def scenario_specs(draw: DrawFn, max_agents: int = 3, max_resources: int = 4,
                   max_goal_classes: int = 6, max_atoms: int = 4, max_actions: int = 4,
                   max_plan: int = 3, option_strategy: SearchStrategy[Options] | None = None,
                   handover: bool = False) -> ScenarioSpec:
    """A small random scenario that compiles and that the encoding covers: robots R1..,
    resources M1.., atoms over p, q, .. and items X, Y, actions act1.., goal classes G1..
    each with the robots that may formulate it (static facts ``(may-g1 R1)``).  The initial
    facts are chosen so that G1 can be formulated at time 0 when that is possible at all,
    and the end condition is false at time 0.

    `handover=True` draws only scenarios built for the promise handover: two or more robots,
    G1 promises and locks a resource, G2 (another robot's) is formulated from G1's promise
    and needs that resource, promises (replicated) and PROMISE-r resources on; their other
    parts are as random as always."""
    robots = tuple(f"R{i + 1}" for i in range(draw(st.integers(1 + handover, max_agents))))
    resources = tuple(f"M{i + 1}" for i in range(draw(st.integers(1, max_resources))))
    atoms = draw(atom_sets(max_atoms))
    actions = tuple(draw(action_specs(f"act{i + 1}", atoms))
                    for i in range(draw(st.integers(1, max_actions))))
    classes, owners, awaited = draw(goal_classes(robots, atoms, actions, resources,
                                                 max_goal_classes, max_plan, handover))
    agents = tuple(draw(agent_specs(r, atoms)) for r in robots)
    drawn = draw(st.lists(st.sampled_from(list(atoms.shared)), unique=True))
    first = next(ag for ag in agents if (owner_pred("G1"), (ag.name,)) in owners)
    shared = initial_facts(drawn, atoms, classes[0], first, owners, awaited)
    end_atom = draw(st.sampled_from(list(atoms.shared)))
    end = (end_atom, end_atom in shared)
    preds = atoms.predicates + tuple(PredicateSpec(owner_pred(g.name), ("robot",))
                                     for g in classes)
    opts = draw(option_strategy if option_strategy is not None else options())
    if handover:
        opts = replace(opts, use_promises=True, replicate_promises=True, promise_resources=True)
    spec = ScenarioSpec("random", {"robot": robots, "item": atoms.items}, preds, actions,
                        classes, agents, shared, owners, draw(end_conditions(atoms, *end)),
                        opts, horizon=draw(small_times(5, MAX_TIME)), source="strategies:random")
    note(describe_spec(spec))
    return spec


@st.composite
def agent_specs(draw: DrawFn, robot: str, atoms: Atoms) -> AgentSpec:
    """A robot's agent: its initial local facts, and whether it may stall (failure
    injection)."""
    local = draw(st.lists(st.sampled_from(list(atoms.local)), unique=True)) if atoms.local else []
    return AgentSpec(robot, robot, tuple(local), may_stall=draw(st.booleans()))


@st.composite
def goal_classes(draw: DrawFn, robots: Sequence[str], atoms: Atoms,
                 actions: Sequence[ActionSpec], resources: Sequence[str], max_classes: int,
                 max_plan: int, handover: bool = False
                 ) -> tuple[tuple[GoalClassSpec, ...], tuple[Atom, ...], tuple[str, ...]]:
    """G1.., the static owner facts, and the promised literals that classes wait for.  A
    class may build on an earlier class's promise (see `goal_class_specs`); its owners are
    then other robots where there are any.  With `handover`, G2 builds on G1, and the last
    robot may not formulate G1."""
    classes: list[GoalClassSpec] = []
    owners: list[Atom] = []
    awaited: list[str] = []
    for i in range(draw(st.integers(1 + handover, max(1 + handover, max_classes)))):
        promisers = [g for g in classes if g.promises]
        if handover and i == 1:
            after = classes[0]
        else:
            after = draw(st.none() | st.sampled_from(promisers)) if promisers else None
        g = draw(goal_class_specs(f"G{i + 1}", atoms, actions, resources, max_plan, after,
                                  handover and i <= 1))
        classes.append(g)
        if after is not None:
            p = after.promises[0]
            awaited.append(literal_text((p.pred, p.terms), p.negated))
        others = [r for r in robots
                  if after is None or (owner_pred(after.name), (r,)) not in owners]
        if handover and i == 0:
            others = list(robots[:-1])
        who = draw(st.sets(st.sampled_from(others or list(robots)), min_size=1))
        owners += [(owner_pred(g.name), (r,)) for r in sorted(who)]
    return tuple(classes), tuple(owners), tuple(awaited)


def initial_facts(drawn: Sequence[Atom], atoms: Atoms, g: GoalClassSpec, agent: AgentSpec,
                  static: Sequence[Atom], awaited: Sequence[str] = ()) -> tuple[Atom, ...]:
    """The drawn shared facts, changed in as few atoms as possible (earliest atoms first)
    so that `agent` can formulate `g` at time 0 and, where that also works, the `awaited`
    literals (what other classes wait to be promised) are false; unchanged when `g` cannot
    be formulated by any choice of facts (its precondition is contradictory, or needs local
    facts the agent lacks)."""
    world = frozenset(agent.local_facts) | frozenset(static)
    binding = {"?r": agent.name}
    objects = {"robot": (agent.name,), "item": atoms.items}
    pre = ground(parse_formula(g.precondition, source="strategies"), objects, binding)
    waits = [ground(parse_formula(w, source="strategies"), objects) for w in awaited]
    for need in (lambda f: holds(pre, f) and not any(holds(w, f) for w in waits),
                 lambda f: holds(pre, f)):
        for k in range(len(atoms.shared) + 1):
            for flip in itertools.combinations(atoms.shared, k):
                facts = frozenset(drawn).symmetric_difference(flip)
                if need(facts | world):
                    return tuple(sorted(facts))
    return tuple(sorted(drawn))


@st.composite
def end_conditions(draw: DrawFn, atoms: Atoms, first: Atom, negated: bool) -> str:
    """A conjunction whose first literal (chosen false in the initial facts, so the
    scenario does not end before it starts) is `first` or its negation, optionally with a
    further formula."""
    lit = literal_text(first, negated)
    more = draw(st.none() | formulas(atoms.shared, 1))
    return lit if more is None else f"(and {lit} {more})"


def scenarios(**kwargs: object) -> SearchStrategy[Scenario]:
    """Compiled random scenarios (the keyword arguments are those of `scenario_specs`)."""
    return scenario_specs(**kwargs).map(compile_scenario)


@dataclass(frozen=True)
class Reached:
    """A state of `scn` and the path of labelled steps from the initial state to it."""
    scn: Scenario
    state: State
    path: tuple[tuple[Step, State], ...]

    def __iter__(self) -> Iterator[object]:
        """Unpacks as (scn, state, path)."""
        return iter((self.scn, self.state, self.path))

    def __repr__(self) -> str:
        labels = ", ".join(st.label(self.scn.agents) for st, _ in self.path) or "initial state"
        return f"Reached({self.scn.name}: t={self.state.now} after [{labels}])"

    def _repr_pretty_(self, p, cycle: bool) -> None:
        """Hypothesis prints a failing example with this (not the dataclass fields)."""
        p.text(repr(self))


@st.composite
def reachable_states(draw: DrawFn, scn: Scenario | SearchStrategy[Scenario],
                     max_steps: int = 12) -> Reached:
    """A random walk over `successors`: a length (uniform in 0..max_steps), then one
    successor index per step; shorter walks and index 0 are what shrinking moves to.  The
    walk stops early where no step is enabled.  `scn` may be a scenario or a strategy."""
    if isinstance(scn, SearchStrategy):
        scn = draw(scn)
    s = initial_state(scn)
    path: list[tuple[Step, State]] = []
    for _ in range(draw(st.sampled_from(range(max_steps + 1)))):
        succ = successors(scn, s)
        if not succ:
            break
        step, s = succ[draw(st.integers(0, len(succ) - 1))]
        path.append((step, s))
    reached = Reached(scn, s, tuple(path))
    note(repr(reached))
    return reached


# --------------------------------------------------------------------------------------------
# Reading a spec
# --------------------------------------------------------------------------------------------

def describe_spec(spec: ScenarioSpec) -> str:
    """The spec in a few lines: options, atoms and initial facts, actions, goal classes with
    their owners, agents, end condition.  Shown by the strategies on a failing example."""
    o = spec.options
    lines = [f"scenario {spec.name}: semantics={o.semantics} promises={o.use_promises} "
             f"replicate={o.replicate_promises} promise_resources={o.promise_resources} "
             f"pending_timeout={o.pending_timeout} reformulate_after={o.reformulate_after} "
             f"locks={o.locks} expiry={o.promise_expiry} latency={o.latency} "
             f"til_planning={o.til_planning} "
             f"horizon={spec.horizon}"]
    shared = " ".join(atom_text(a) for a in spec.shared_facts) or "-"
    lines.append(f"  initially {shared}")
    lines += [f"  {_action_line(a)}" for a in spec.actions]
    owners: dict[str, list[str]] = {}
    for pred, args in spec.static_facts:
        owners.setdefault(pred, []).extend(args)
    lines += [f"  {_goal_line(g, owners)}" for g in spec.goal_classes]
    for ag in spec.agents:
        local = " ".join(atom_text(a) for a in ag.local_facts)
        lines.append(f"  agent {ag.name}" + (" may stall" if ag.may_stall else "")
                     + (f" local {local}" if local else ""))
    lines.append(f"  end when {spec.end_condition}")
    return "\n".join(lines)


def _action_line(a: ActionSpec) -> str:
    conds = " ".join(f"{c.when}:{c.formula}" for c in a.conditions) or "-"
    effs = " ".join(("+" if e.positive else "-") + atom_text((e.pred, e.terms)) for e in a.effects)
    extra = (" may fail" if a.may_fail else "") + (
        f" timeout {a.pending_timeout}" if a.pending_timeout is not None else "")
    return f"action {a.name} [{a.duration[0]},{a.duration[1]}]s if {conds} do {effs or '-'}{extra}"


def _goal_line(g: GoalClassSpec, owners: dict[str, list[str]]) -> str:
    who = ",".join(owners.get(owner_pred(g.name), [])) or "nobody"
    proms = " ".join(f"{literal_text((p.pred, p.terms), p.negated)}@+{p.offset}"
                     + (" dni" if p.dni else "") for p in g.promises) or "-"
    plans = " | ".join(" ".join(a for a, _ in p.steps) + (f" when {p.when}" if p.when else "")
                       for p in g.plans)
    res = ",".join(g.resources) or "-"
    return (f"goal {g.name} by {who} pre {g.precondition} lookahead {g.lookahead} "
            f"resources {res} promises {proms} plans {plans}")


__all__ = ["scenario_specs", "scenarios", "reachable_states", "describe_spec", "Reached",
           "Atoms", "atom_sets", "formulas", "literals", "action_specs", "promise_specs",
           "plan_specs", "goal_class_specs", "goal_classes", "agent_specs", "options",
           "initial_facts", "end_conditions", "owner_pred", "MAX_TIME"]
