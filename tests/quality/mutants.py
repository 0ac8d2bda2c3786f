"""Mutants: each one small deliberate bug in the executive, the encoding or the From/Until
code, applied by patching ONE function (or one entry of a dispatch table) for the duration of
a `with applied(m):` block.  The shipped files are never edited.

Where the buggy function can be a wrapper around the shipped one it is, so the mutant stays
one bug away from the code as it evolves; the rest are the shipped body with one line changed
(marked `# BUG`).  Collaborators are looked up through their modules, as the shipped code
does, so a mutant sees other patches and the shipped code sees the mutant.
"""
from __future__ import annotations

import contextlib
from dataclasses import dataclass, replace
from typing import Callable, Iterator
from unittest import mock

import z3

from promisecheck.encodings import formula_z3, transition
from promisecheck.encodings.layout import StateVars
from promisecheck.encodings.transition import Encoding, Selector
from promisecheck.model import executive, formula
from promisecheck.model.formula import GNode, GNot, Promised
from promisecheck.model.scenario import Scenario
from promisecheck.model.state import Goal, Mode, Outcome, State

from . import crosschecks

# The shipped functions the wrappers call, taken once at import (before any patch).
_effect_advance_time = executive.effect_advance_time
_effect_retract_goal = executive.EFFECTS["retract_goal"]
_effect_finish_action = executive.EFFECTS["finish_action"]
_withdraw_promises = executive._withdraw_promises
_cx_node = formula._cx_node
_next_event = Encoding.next_event
_effect_acquire_delayed = Encoding.effect_acquire_delayed


# ============================================================================ executive
def is_promising_from_commit(scn: Scenario, g: Goal) -> bool:
    """executive.is_promising with promises active from COMMITTED: issued at formulation."""
    return g.mode in (Mode.COMMITTED, Mode.DISPATCHED)  # BUG: DISPATCHED only


def retract_keeps_failed_locks(scn: Scenario, s: State, a: int) -> State:
    """effect_retract_goal without the lock release when the goal FAILED."""
    g = s.agents[a].goal
    out = _effect_retract_goal(scn, s, a)
    if g.outcome != Outcome.FAILED:
        return out
    return replace(out, locks=out.locks | {(r, a) for r in g.acquired})  # BUG: release dropped


def advance_time_one_late(scn: Scenario, s: State, to: int) -> State:
    """effect_advance_time that lands one second after the event it jumps to."""
    return _effect_advance_time(scn, s, to + 1)  # BUG: to


def advance_ignores_start_action(scn: Scenario, s: State) -> bool:
    """can_advance_time whose urgency check forgets start_action: time passes while a robot
    could start its next action."""
    if s.ended or executive.next_event(scn, s) is None:
        return False
    return not any(st.name in executive.PROGRESS_STEPS and st.name != "start_action"  # BUG
                   for st in executive._discrete_steps(scn, s))


def withdraw_keeps_failed_promises(scn: Scenario, s: State, a: int, failed: bool) -> State:
    """_withdraw_promises that keeps every promise of a failed goal alive as an orphan."""
    if not failed:
        return _withdraw_promises(scn, s, a, failed)
    kept = set(executive.goal_promises(scn, s, a, s.agents[a].goal))  # BUG: only dni ones
    if not kept:
        return s
    return executive._set_agent(s, a, orphans=s.agents[a].orphans | kept)


def finish_skips_an_action(scn: Scenario, s: State, a: int) -> State:
    """effect_finish_action that advances the plan position by two."""
    out = _effect_finish_action(scn, s, a)
    return executive._set_goal(out, a, pos=out.agents[a].goal.pos + 1)  # BUG: the shipped effect's + 1 only


# ============================================================================ encoding
FORGOTTEN = "now"
"""The variable whose frame the `_transition` mutant forgets."""


def transition_forgets_frame(self: Encoding, i: int) -> z3.BoolRef:
    """Encoding._transition whose frame forgets FORGOTTEN: a step that does not write it
    leaves it unconstrained."""
    v, w, sel = self.sv(i), self.sv(i + 1), self.sel(i)
    cases = self.step_cases(v, sel)
    conj = [transition._or(z3.And(self.picked(sel, k, a), g) for k, a, g, _ in cases)]
    conj.append(self.canonical_selector(sel))
    writes: dict[str, list[tuple[z3.BoolRef, z3.ExprRef]]] = {}
    for k, a, _, upd in cases:
        p = self.picked(sel, k, a)
        for name, e in upd.items():
            writes.setdefault(name, []).append((p, e))
    cur, nxt = v.all_vars(), w.all_vars()
    for name, var in nxt.items():
        value = var == transition._select(writes.get(name, []), cur[name])
        if name == FORGOTTEN:  # BUG: no frame, only the writers' values
            value = z3.Implies(transition._or(p for p, _ in writes.get(name, [])), value)
        conj.append(value)
    return z3.And(conj)


def guard_timeout_strict(self: Encoding, v: StateVars, a: int) -> z3.BoolRef:
    """guard_timeout_action with > for >=: the timeout fires a second late."""
    has, t = self.timeout_of(v, a)
    return z3.And(self.waiting_action(v, a), has, z3.UGT(v.now, v.waiting[a] + t),  # BUG: UGE
                  z3.Not(self.cond_holds(v, a)))


def next_event_one_late(self: Encoding, v: StateVars) -> tuple[z3.BoolRef, z3.BitVecRef]:
    """Encoding.next_event one second after the earliest event."""
    has, best = _next_event(self, v)
    return has, best + 1  # BUG: best


def deadlocked_without_time(self: Encoding, v: StateVars) -> z3.BoolRef:
    """Encoding.deadlocked missing the disjunct 'time can advance' of 'something can fire'."""
    return z3.And(z3.Not(v.ended), z3.Not(self.urgent(v)))  # BUG: ¬guard_advance_time dropped


def acquire_delayed_keeps_token(self: Encoding, v: StateVars, a: int, sel: Selector
                                ) -> dict[str, z3.ExprRef]:
    """Encoding.effect_acquire_delayed without the release of PROMISE-r in the handover."""
    u = _effect_acquire_delayed(self, v, a, sel)
    return {name: e for name, e in u.items() if not name.startswith("owner_PROMISE-")}  # BUG


def urgent_forgets_finish(self: Encoding, v: StateVars) -> z3.BoolRef:
    """Encoding.urgent that forgets finish_action: time passes over an ended action."""
    terms = [self.guard_end_scenario(v)]
    for a in range(self.n):
        terms += [self.any_enabled(v, k, a) for k in executive.PROGRESS_STEPS
                  if k not in ("end_scenario", "finish_action")]  # BUG: finish_action is urgent
    return transition._or(terms)


# ============================================================================ From/Until
def cx_not_unswapped(g: GNode, w: object) -> Promised:
    """formula._cx_node whose negation flips sat but leaves From and Until in place."""
    if not isinstance(g, GNot):
        return _cx_node(g, w)
    p = formula._cx_node(g.child, w)
    return Promised(not p.sat, p.from_, p.until, p.from_goals, p.until_goals)  # BUG: swap


def z3_paper_not_keeps_goal_maps(b: object, g: GNot, kids: list[formula_z3.ZPromised]
                                 ) -> formula_z3.ZPromised:
    """formula_z3's paper negation: From and Until swap, their goal maps stay in place."""
    k = kids[0]
    return formula_z3.ZPromised(z3.Not(k.sat), k.until, k.from_,
                                k.from_goals, k.until_goals)  # BUG: until_goals, from_goals


def z3_formulable_closed_window(zp: formula_z3.ZPromised, now: z3.BitVecRef, lookahead: int,
                                semantics: str = "cx", promises_enabled: bool = True
                                ) -> z3.BoolRef:
    """formula_z3.z3_formulable with F − now ≤ lt for F − now < lt (cx)."""
    if not promises_enabled:
        return zp.sat
    width = max(now.size(), lookahead.bit_length()) + 1
    start, t = z3.ZeroExt(width - now.size(), now), z3.ZeroExt(width - now.size(), zp.from_.t)
    window = z3.BitVecVal(lookahead, width)
    if semantics == "cx":
        promised = z3.And(zp.from_.has, z3.ULE(start, t), z3.ULE(t - start, window))  # BUG: ULT
    else:
        promised = z3.And(zp.from_.has, z3.ULE(t, start + window))
    return z3.Or(zp.sat, promised)


# ============================================================================ the table
@dataclass(frozen=True)
class Mutant:
    """One planted bug: what it patches (`target`, and `item` for a dispatch-table entry),
    the buggy function, the cross-check expected to catch it and where that check looks."""
    name: str
    description: str
    target: str
    new: Callable
    check: str
    space: crosschecks.Space
    item: object = None

    @property
    def patches(self) -> str:
        if self.item is None:
            return self.target
        return f"{self.target}[{getattr(self.item, '__name__', repr(self.item))}]"


@contextlib.contextmanager
def applied(m: Mutant) -> Iterator[Mutant]:
    """The mutant patched in; the shipped function back on exit."""
    if m.item is None:
        patch = mock.patch(m.target, m.new)
    else:
        patch = mock.patch.dict(m.target, {m.item: m.new})
    with patch:
        yield m


EX = "promisecheck.model.executive"
ENC = "promisecheck.encodings.transition.Encoding"
SEEDS = tuple(range(6))

MUTANTS: tuple[Mutant, ...] = (
    Mutant("promises-at-formulation", "promises active from COMMITTED, not from dispatch",
           f"{EX}.is_promising", is_promising_from_commit,
           "one_step_agreement", ("scenario3", SEEDS, 30)),
    Mutant("lock-kept-on-failure", "retract_goal of a FAILED goal does not release its locks",
           f"{EX}.EFFECTS", retract_keeps_failed_locks,
           "trace_inclusion", ("failing-start", tuple(range(10)), 40), item="retract_goal"),
    Mutant("advance-time-one-late", "advance_time lands one second after the next event",
           f"{EX}.effect_advance_time", advance_time_one_late,
           "trace_inclusion", ("scenario3", SEEDS, 40)),
    Mutant("urgency-ignores-start", "time advances while start_action is enabled",
           f"{EX}.can_advance_time", advance_ignores_start_action,
           "one_step_agreement", ("scenario3", SEEDS, 30)),
    Mutant("promise-kept-on-failure", "a failed goal's promises are not withdrawn",
           f"{EX}._withdraw_promises", withdraw_keeps_failed_promises,
           "one_step_agreement", ("failing-start", SEEDS, 30)),
    Mutant("plan-position-plus-two", "finish_action advances the plan position by two",
           f"{EX}.EFFECTS", finish_skips_an_action,
           "one_step_agreement", ("scenario3", SEEDS, 30), item="finish_action"),
    Mutant("frame-forgets-now", f"the frame forgets `{FORGOTTEN}`: every step but advance_time "
           "leaves it unconstrained", f"{ENC}._transition", transition_forgets_frame,
           "one_step_agreement", ("scenario3", SEEDS, 30)),
    Mutant("timeout-guard-strict", "timeout_action guard now > waiting + timeout for >=",
           f"{ENC}.guard_timeout_action", guard_timeout_strict,
           "one_step_agreement", ("bug-timeout-shorter-than-promise", SEEDS, 30)),
    Mutant("next-event-one-late", "the encoding's next event is one second late",
           f"{ENC}.next_event", next_event_one_late,
           "trace_inclusion", ("scenario3", SEEDS, 40)),
    Mutant("deadlock-missing-disjunct", "deadlocked ignores that time can advance",
           f"{ENC}.deadlocked", deadlocked_without_time,
           "catalogue_verdicts", ("scenario3", "deadlock_freedom", 8)),
    Mutant("handover-keeps-token", "acquire_delayed does not release PROMISE-r",
           f"{ENC}.effect_acquire_delayed", acquire_delayed_keeps_token,
           "one_step_agreement", ("handover", SEEDS, 30)),
    Mutant("urgency-forgets-finish", "time advances while finish_action is enabled",
           f"{ENC}.urgent", urgent_forgets_finish,
           "one_step_agreement", ("scenario3", SEEDS, 30)),
    Mutant("cx-not-unswapped", "cx negation keeps From and Until in place",
           "promisecheck.model.formula._cx_node", cx_not_unswapped,
           "formula_agreement", "cx"),
    Mutant("z3-paper-not-goal-maps", "z3 paper negation swaps From/Until but not their goal maps",
           "promisecheck.encodings.formula_z3._PAPER", z3_paper_not_keeps_goal_maps,
           "formula_agreement", "paper", item=GNot),
    Mutant("z3-lookahead-closed", "z3 cx lookahead window F − now ≤ lt for < lt",
           "promisecheck.encodings.formula_z3.z3_formulable", z3_formulable_closed_window,
           "formula_agreement", "cx"),
)


# ============================================================================ detection
@dataclass(frozen=True)
class Evidence:
    """What caught a mutant: the cross-check, the input it failed on, what disagreed."""
    mutant: str
    check: str
    input: crosschecks.Input
    detail: str


def detects(m: Mutant) -> Evidence | None:
    """Run the mutant's cross-check over its search space with the mutant patched in; the
    first disagreement, or None if the cross-check misses the bug."""
    check = crosschecks.CHECKS[m.check]
    with applied(m):
        found = check.search(crosschecks.Context(), m.space)
    if found is None:
        return None
    inp, detail = found
    return Evidence(m.name, m.check, inp, detail)


def passes_without(ev: Evidence) -> str | None:
    """The same cross-check on the same input with the shipped code: None when it passes."""
    return crosschecks.CHECKS[ev.check].run(crosschecks.Context(), ev.input)
