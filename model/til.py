"""Promises as timed initial literals in plan expansion (docs/cx.md §9.3, `Options.til_planning`).

A planner sees every promise its agent knows as a timed initial literal (planning/pddl.py).
A plan-library plan stands for the plan a planner would find; it survives the translation
only while no such literal falsifies one of its conditions before the plan's sequential
schedule has used it.  This module computes, once per plan at compile time, what the plan
relies on: each literal and the last second (after `now`) at which a promise of its
complement still breaks the plan.  The executive (`choose_plan`) and the encoding
(`_commit_plan`) both read it from `Plan.til_needs`.
"""
from __future__ import annotations

import functools
import math
from fractions import Fraction
from typing import TYPE_CHECKING, Mapping, Sequence

from promisecheck.model.formula import (
    Atom,
    Formula,
    GAnd,
    GAtom,
    GForall,
    GNode,
    GNot,
    ground,
    parse_formula,
)

if TYPE_CHECKING:  # pragma: no cover - model/scenario.py imports this module
    from promisecheck.model.scenario import ActionInstance, ActionSpec

TilNeed = tuple[Atom, bool, int]
"""(atom, positive, deadline): the plan needs the literal (atom if positive, else its
negation); a promise of the complement whose valid-at is at most now + deadline breaks it."""


def required_literals(g: GNode) -> frozenset[tuple[Atom, bool]]:
    """The literals a ground condition requires outright: atoms and negated atoms reached
    through conjunctions (and expanded foralls).  A disjunction, an exists or an equality
    requires no single literal, so it contributes none."""
    if isinstance(g, GAtom):
        return frozenset({(g.atom, True)})
    if isinstance(g, GNot) and isinstance(g.child, GAtom):
        return frozenset({(g.child.atom, False)})
    if isinstance(g, (GAnd, GForall)):
        return frozenset().union(*(required_literals(c) for c in g.children))
    return frozenset()


def condition_deadline(index: int, starts: Sequence[Fraction], when: str) -> int:
    """The last integer Δ ≥ 0 at which a TIL of the complement breaks a condition of action
    `index` in the sequential schedule (starts[i] = the PDDL durations before action i; each
    action starts ε after the previous one ends, ε → 0).  At start, at time S = starts[i] + iε:
    broken iff Δ < S (conditions come before effects at one instant), so Δ ≤ ⌊starts[i]⌋ (Δ = 0
    counts: a due promise is written into `:init`).  Over all / at end, up to E = starts[i+1] +
    iε: broken iff Δ < E, so Δ ≤ ⌈starts[1]⌉ − 1 for the first action and ⌊starts[i+1]⌋ for
    the others."""
    if when == "start":
        return math.floor(starts[index])
    end = starts[index + 1]
    return max(0, math.ceil(end) - 1 if index == 0 else math.floor(end))


def plan_needs(actions: Sequence["ActionInstance"], specs: Mapping[str, "ActionSpec"],
               objects: Mapping[str, Sequence[str]]) -> tuple[TilNeed, ...]:
    """What a plan relies on, for the TIL rule: per literal required by one of its actions
    and not established by an earlier action of the plan (an add for a positive literal, a
    delete for a negative one), the latest deadline (`condition_deadline`).  `actions` are
    `ActionInstance`s, `specs` the scenario's `ActionSpec`s by name."""
    starts = [Fraction(0)]
    for act in actions:
        starts.append(starts[-1] + Fraction(str(specs[act.action.name].pddl_duration)))
    made: set[tuple[Atom, bool]] = set()
    need: dict[tuple[Atom, bool], int] = {}
    for i, act in enumerate(actions):
        spec = specs[act.action.name]
        binding = {p: v for (p, _), v in zip(spec.params, act.action.args)}
        for c in spec.conditions:
            g = ground(_parsed(c.formula, spec.name), objects, binding)
            for lit in required_literals(g) - made:
                need[lit] = max(need.get(lit, -1), condition_deadline(i, starts, c.when))
        made |= {(x, True) for x in act.adds} | {(x, False) for x in act.deletes}
    return tuple(sorted((atom, pos, t) for (atom, pos), t in need.items()))


@functools.lru_cache(maxsize=1024)
def _parsed(text: str, action: str) -> Formula:
    return parse_formula(text, source=f"action {action}")


def contradicts(need: TilNeed, atom: Atom, negated: bool, valid_at: int, now: int) -> bool:
    """A promise (atom, negated, valid-at) breaks the need at time `now`: it promises the
    complement of the needed literal at valid-at ≤ now + deadline (a promise already due,
    valid-at ≤ now, is a fact of the planner's initial state and breaks it too)."""
    n_atom, positive, deadline = need
    return n_atom == atom and negated == positive and valid_at - now <= deadline
