"""PDDL 2.2 text for one planner call of the CX, and the same problem for unified-planning.

`domain_pddl` writes the scenario's durative actions; `problem_pddl` writes what one agent
knows when it expands one goal (docs/cx.md §7.1, §9.1): its view of the facts, every
active promise it knows as a timed initial literal, and the goal class's objective.  Time 0
of the problem is the agent's `now`.  `up_problem` parses this very text with
unified-planning's PDDLReader (objects the reader would take for predicates renamed, see
`reader_renames`), so the text and the UP problem cannot disagree.

Layout: the objects of every type that some action schema names (Xenonite: locations,
machine states, materials) are domain constants, all other objects (robots, containers,
machines) are problem objects.  docs/planning.md explains the promise translation.
"""
from __future__ import annotations

import functools
import re
from dataclasses import dataclass
from fractions import Fraction
from typing import TYPE_CHECKING, Any, Iterable, Mapping

from promisecheck.model.errors import InputError
from promisecheck.model.executive import view, visible_promises
from promisecheck.model.formula import (
    And,
    Atom,
    Equals,
    Exists,
    Forall,
    Formula,
    Imply,
    Not,
    Or,
    Pred,
    free_variables,
    parse_formula,
    substitute,
    to_pddl,
)
from promisecheck.model.scenario import ActionSpec, GoalClassSpec, Scenario, Slot
from promisecheck.model.state import State

if TYPE_CHECKING:  # pragma: no cover
    import unified_planning.model

BASE_REQUIREMENTS = (":typing", ":durative-actions", ":timed-initial-literals",
                     ":negative-preconditions", ":equality")
_QUALIFIER = {"start": "at start", "all": "over all", "end": "at end"}
_NAME = re.compile(r"[^A-Za-z0-9_-]+")


@dataclass(frozen=True)
class Til:
    """A timed initial literal `(at delta (atom))`, or `(at delta (not (atom)))` if negated."""
    delta: int
    atom: Atom
    negated: bool


# --------------------------------------------------------------------------------------------
# Names and small helpers
# --------------------------------------------------------------------------------------------

def pddl_name(text: str) -> str:
    """A PDDL name for a free-form label: letters, digits, '-' and '_', starting with a letter."""
    name = _NAME.sub("-", text).strip("-") or "x"
    return name if name[0].isalpha() else "n" + name


def number(x: float | int | Fraction) -> str:
    """A number as PDDL text: `20`, not `20.0`; exact decimals for decimal fractions."""
    f = Fraction(x) if not isinstance(x, float) else Fraction(str(x))
    if f.denominator == 1:
        return str(f.numerator)
    for digits in range(1, 10):
        scaled = f * 10 ** digits
        if scaled.denominator == 1:
            return f"{'-' if f < 0 else ''}{abs(scaled.numerator) // 10 ** digits}." \
                   f"{abs(scaled.numerator) % 10 ** digits:0{digits}d}"
    return repr(float(f))


def atom_pddl(atom: Atom, negated: bool = False) -> str:
    text = "(" + " ".join((atom[0],) + atom[1]) + ")"
    return f"(not {text})" if negated else text


def _term(term: str) -> str:
    """Variables in lower case, object names in upper case, as parse_formula normalises them."""
    return term.lower() if term.startswith("?") else term.upper()


def object_types(scn: Scenario) -> dict[str, str]:
    """Each object's one declared type; InputError if an object is listed under two types."""
    out: dict[str, str] = {}
    for kind, names in scn.spec.objects.items():
        for n in names:
            name, kind_l = n.upper(), kind.lower()
            if name in out and out[name] != kind_l and kind_l != "object":
                if out[name] != "object":
                    raise InputError(f"object {name} has two types, {out[name]} and {kind_l}; "
                                     "PDDL export needs one type per object",
                                     source=scn.spec.source)
            if name not in out or out[name] == "object":
                out[name] = kind_l
    return out


def _schema_objects(a: ActionSpec) -> set[str]:
    names = set()
    for c in a.conditions:
        names |= _formula_objects(parse_formula(c.formula, source=f"action {a.name}"))
    for e in a.effects:
        names |= {t.upper() for t in e.terms if not t.startswith("?")}
    return names


def _formula_objects(f: Formula) -> set[str]:
    match f:
        case Pred(_, terms):
            return {t for t in terms if not t.startswith("?")}
        case Equals(a, b):
            return {t for t in (a, b) if not t.startswith("?")}
        case Not(child):
            return _formula_objects(child)
        case And(children) | Or(children):
            return set().union(*map(_formula_objects, children)) if children else set()
        case Imply(a, b):
            return _formula_objects(a) | _formula_objects(b)
        case Forall(_, body) | Exists(_, body):
            return _formula_objects(body)
    raise TypeError(f"not a formula: {f!r}")


def constants(scn: Scenario) -> frozenset[str]:
    """Objects declared as domain constants: all objects of each type an action schema names."""
    types = object_types(scn)
    named = set().union(*(_schema_objects(a) for a in scn.spec.actions))
    unknown = sorted(n for n in named if n not in types)
    if unknown:
        raise InputError(f"action schemas name unknown objects: {', '.join(unknown)}",
                         source=scn.spec.source)
    kinds = {types[n] for n in named}
    return frozenset(n for n, k in types.items() if k in kinds)


def _requirements(formulas: Iterable[Formula]) -> tuple[str, ...]:
    """The base requirements plus those the formulas use (disjunction, quantifiers)."""
    used: set[str] = set()
    for f in formulas:
        used |= _features(f)
    extra = [r for r in (":disjunctive-preconditions", ":existential-preconditions",
                         ":universal-preconditions") if r in used]
    return BASE_REQUIREMENTS + tuple(extra)


def _features(f: Formula) -> set[str]:
    match f:
        case Pred() | Equals():
            return set()
        case Not(child):
            return _features(child)
        case And(children):
            return set().union(*map(_features, children)) if children else set()
        case Or(children):
            return {":disjunctive-preconditions"}.union(*map(_features, children))
        case Imply(a, b):
            return {":disjunctive-preconditions"} | _features(a) | _features(b)
        case Forall(_, body):
            return {":universal-preconditions"} | _features(body)
        case Exists(_, body):
            return {":existential-preconditions"} | _features(body)
    raise TypeError(f"not a formula: {f!r}")


def _typed(names: Iterable[str], types: Mapping[str, str]) -> list[str]:
    """`A B - t` lines, one per type, in first-seen order."""
    by_type: dict[str, list[str]] = {}
    for n in names:
        by_type.setdefault(types[n], []).append(n)
    return [f"{' '.join(ns)} - {t}" for t, ns in by_type.items()]


# --------------------------------------------------------------------------------------------
# Domain
# --------------------------------------------------------------------------------------------

def domain_name(scn: Scenario) -> str:
    return pddl_name(scn.name).lower()


def _all_formulas(scn: Scenario) -> list[Formula]:
    out = [parse_formula(c.formula, source=f"{scn.spec.source} (action {a.name})")
           for a in scn.spec.actions for c in a.conditions]
    out += [parse_formula(g.objective, source=f"{scn.spec.source} (goal class {g.name})")
            for g in scn.spec.goal_classes if g.objective is not None]
    return out


def _action_pddl(a: ActionSpec, source: str) -> str:
    """One `:durative-action`; all effects are at start or at end (EffectSpec.at_start).
    Timer effects (Dec-2021's machine timer) are not part of the planner's domain."""
    params = " ".join(f"{p.lower()} - {t.lower()}" for p, t in a.params)
    conds = [f"({_QUALIFIER[c.when]} "
             f"{to_pddl(parse_formula(c.formula, source=f'{source} (action {a.name})'))})"
             for c in a.conditions]
    effs = []
    for e in a.effects:
        lit = atom_pddl((e.pred.lower(), tuple(_term(t) for t in e.terms)), not e.positive)
        effs.append(f"(at {'start' if e.at_start else 'end'} {lit})")
    cond = "(and " + " ".join(conds) + ")" if conds else "()"
    eff = "(and " + " ".join(effs) + ")" if effs else "()"
    return (f"  (:durative-action {a.name.lower()}\n"
            f"    :parameters ({params})\n"
            f"    :duration (= ?duration {number(a.pddl_duration)})\n"
            f"    :condition {cond}\n"
            f"    :effect {eff})")


def domain_pddl(scn: Scenario) -> str:
    """The scenario's domain: types, constants, typed predicates, durative actions."""
    types = object_types(scn)
    consts = sorted(constants(scn), key=list(types).index)
    kinds = list(dict.fromkeys([k.lower() for k in scn.spec.objects if k.lower() != "object"]
                               + [t.lower() for p in scn.spec.predicates for t in p.types
                                  if t.lower() != "object"]))
    lines = [f"(define (domain {domain_name(scn)})",
             f"  (:requirements {' '.join(_requirements(_all_formulas(scn)))})",
             f"  (:types {' '.join(kinds)} - object)" if kinds else "",
             "  (:constants " + "\n    ".join(_typed(consts, types)) + ")" if consts else "",
             "  (:predicates"]
    for p in scn.spec.predicates:
        args = "".join(f" ?x{i} - {t.lower()}" for i, t in enumerate(p.types, 1))
        lines.append(f"    ({p.name.lower()}{args})")
    lines[-1] += ")"
    lines += [_action_pddl(a, scn.spec.source) for a in scn.spec.actions]
    lines.append(")")
    return "\n".join(line for line in lines if line) + "\n"


# --------------------------------------------------------------------------------------------
# Problem
# --------------------------------------------------------------------------------------------

def resolve_slot(scn: Scenario, agent: int, slot: int | Slot) -> Slot:
    """The slot, checked to be one of the agent's goals."""
    if not 0 <= agent < len(scn.agents):
        raise InputError(f"agent index {agent} out of range 0..{len(scn.agents) - 1}",
                         source=scn.spec.source)
    if isinstance(slot, int):
        if not 0 <= slot < len(scn.slots):
            raise InputError(f"goal slot {slot} out of range 0..{len(scn.slots) - 1}",
                             source=scn.spec.source)
        slot = scn.slots[slot]
    if slot.agent != agent:
        raise InputError(f"goal {slot.name} belongs to agent {scn.agents[slot.agent]}, "
                         f"not {scn.agents[agent]}", source=scn.spec.source)
    return slot


def goal_class(scn: Scenario, slot: Slot) -> GoalClassSpec:
    return {g.name: g for g in scn.spec.goal_classes}[slot.cls]


def objective(scn: Scenario, slot: Slot) -> Formula:
    """The goal class's objective with the slot's parameters substituted.  InputError for a
    class without objective (START-MACHINE: a fixed plan, never a planner call)."""
    g = goal_class(scn, slot)
    if g.objective is None:
        raise InputError(f"goal class {g.name} has no objective: it is expanded with its fixed "
                         "plan from the plan library, not by a planner", source=scn.spec.source)
    f = substitute(parse_formula(g.objective, source=f"{scn.spec.source} (goal class {g.name})"),
                   dict(slot.args))
    free = free_variables(f)
    if free:
        raise InputError(f"objective of {g.name} has unbound variables {', '.join(sorted(free))} "
                         "after grounding with the goal's parameters", source=scn.spec.source)
    return f


def promise_literals(scn: Scenario, state: State, agent: int
                     ) -> tuple[frozenset[Atom], tuple[Til, ...]]:
    """The agent's initial facts and its TILs.  Every visible active promise becomes a TIL at
    Δ = valid_at − now.  A promise with Δ ≤ 0 is already due: its literal is written into the
    initial state instead (a TIL at 0 would mean the same up to one ε at the plan's start; a
    negative TIL time is not PDDL, and Tamer rejects a TIL at 0 on an initialised fluent)."""
    facts = set(view(scn, state, agent))
    tils: list[Til] = []
    due = []
    for p in visible_promises(scn, state, agent):
        delta = p.valid_at - state.now
        if delta > 0:
            tils.append(Til(delta, p.atom, p.negated))
        else:
            due.append(p)
    for p in sorted(due, key=lambda p: (p.valid_at, not p.negated)):  # deletes, then adds
        (facts.discard if p.negated else facts.add)(p.atom)
    unique = tuple(dict.fromkeys(sorted(tils, key=lambda t: (t.delta, t.atom, t.negated))))
    return frozenset(facts), unique


def problem_name(scn: Scenario, state: State, agent: int, slot: Slot) -> str:
    return pddl_name(f"{slot.name}-{scn.agents[agent]}-t{state.now}").lower()


def problem_pddl(scn: Scenario, state: State, agent: int, slot: int | Slot,
                 epsilon: float | Fraction | None = None) -> str:
    """The planning problem of `agent` expanding `slot` in `state` (docs/cx.md §9.1).

    `epsilon` is the planner separation assumed for this problem; PDDL has no field for it,
    so it is written as a comment (and `up_problem` sets it on the UP problem)."""
    slot = resolve_slot(scn, agent, slot)
    goal = to_pddl(objective(scn, slot))
    types = object_types(scn)
    consts = constants(scn)
    objs = [n for n in types if n not in consts]
    facts, tils = promise_literals(scn, state, agent)
    lines = [f"; agent {scn.agents[agent]} expands {slot.name} at now = {state.now}"]
    if epsilon is not None:
        lines.append(f"; planner separation epsilon = {number(Fraction(str(epsilon)))} s")
    lines += [f"(define (problem {problem_name(scn, state, agent, slot)})",
              f"  (:domain {domain_name(scn)})"]
    if objs:
        lines.append("  (:objects " + "\n    ".join(_typed(objs, types)) + ")")
    lines.append("  (:init")
    lines += [f"    {atom_pddl(a)}" for a in sorted(facts)]
    lines += [f"    (at {t.delta} {atom_pddl(t.atom, t.negated)})" for t in tils]
    lines[-1] += ")"
    lines += [f"  (:goal {goal})", ")"]
    return "\n".join(lines) + "\n"


def reader_renames(scn: Scenario) -> dict[str, str]:
    """Objects renamed for unified-planning's PDDL reader.  The reader lower-cases names and
    resolves a name to a predicate before an object, so the constant READY would be read as
    the predicate `ready`.  Each object whose lower-case name is a predicate, action or type
    name gets a fresh name (READY → READY-OBJ); the text written for users and VAL keeps the
    scenario's names."""
    taken = {p.name.lower() for p in scn.spec.predicates} | {a.name.lower() for a in
                                                              scn.spec.actions}
    taken |= {k.lower() for k in scn.spec.objects} | {"object"}
    names = set(object_types(scn))
    out: dict[str, str] = {}
    for n in names:
        if n.lower() in taken:
            new = n + "-OBJ"
            while new.lower() in taken or new in names or new in out.values():
                new += "-OBJ"
            out[n] = new
    return out


def rename_objects(text: str, renames: Mapping[str, str]) -> str:
    """The PDDL text with each object token renamed (tokens are delimited by blanks and
    parentheses; object names are upper case, predicate names lower case)."""
    if not renames:
        return text
    pattern = re.compile(r"(?<=[\s(])(" + "|".join(map(re.escape, renames)) + r")(?=[\s)])")
    return pattern.sub(lambda m: renames[m.group(1)], text)


def names_of(scn: Scenario) -> dict[str, str]:
    """The name a planner answers with (lower case, as unified-planning read it, renamed by
    `reader_renames`) → the scenario's spelling, for actions and objects."""
    out = {a.name.lower(): a.name for a in scn.spec.actions}
    out.update({n.lower(): n for n in object_types(scn)})
    out.update({new.lower(): old for old, new in reader_renames(scn).items()})
    return out


def up_problem(scn: Scenario, state: State, agent: int, slot: int | Slot,
               epsilon: float | Fraction | None = None) -> "unified_planning.model.Problem":
    """`problem_pddl` read by unified-planning's PDDLReader, so the text and the problem
    agree; promises are the problem's timed effects at Δ.  Names are lower case, and objects
    that clash with a predicate are renamed (`reader_renames`); `names_of` maps them back."""
    return read_pddl(domain_pddl(scn), problem_pddl(scn, state, agent, slot, epsilon), epsilon,
                     reader_renames(scn))


def read_pddl(domain: str, problem: str, epsilon: float | Fraction | None = None,
              renames: Mapping[str, str] | None = None) -> "unified_planning.model.Problem":
    """A UP problem from PDDL text, objects renamed first (`reader_renames`).  The domain's
    parse is cached (it is most of the reader's 0.4 s), through the reader's internals of
    unified-planning 1.3; other versions fall back to `parse_problem_string`."""
    renames = renames or {}
    d, p = rename_objects(domain, renames), rename_objects(problem, renames)
    reader = _reader()
    try:
        from unified_planning.io.pddl_reader import parse_string
        d, p = d.replace("\t", " ").lower(), p.replace("\t", " ").lower()
        parsed = reader._parse_problem(_parsed_domain(d), d,
                                       parse_string(reader._pp_problem, p, parse_all=True), p)
    except (ImportError, AttributeError):  # pragma: no cover - another unified-planning
        parsed = reader.parse_problem_string(d, p)
    if epsilon is not None:
        parsed.epsilon = Fraction(str(epsilon))
    return parsed


@functools.cache
def _reader() -> Any:
    from unified_planning.io import PDDLReader
    return PDDLReader(environment=planning_environment())


@functools.lru_cache(maxsize=8)
def _parsed_domain(lowered: str) -> Any:
    from unified_planning.io.pddl_reader import parse_string
    return parse_string(_reader()._pp_domain, lowered, parse_all=True)


@functools.cache
def planning_environment() -> "unified_planning.environment.Environment":
    """This process's UP environment for promisecheck's problems: no credits are printed, and
    Kairos is registered when installed.  (The global environment stays untouched.)"""
    from unified_planning.environment import Environment
    env = Environment()
    env.credits_stream = None
    try:
        import up_kairos
    except ImportError:  # pragma: no cover - optional planner
        return env
    up_kairos.register(env)
    return env
