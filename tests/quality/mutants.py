"""Mutants: each one small deliberate bug in the executive, the encoding or the From/Until
code, applied by patching ONE function (or one entry of a dispatch table) for the duration of
a `with applied(m):` block.  The shipped files are never edited.

A mutant is either a wrapper around the shipped function (it calls it, so it stays one bug
away from the code as that evolves) or a *source edit*: the shipped function's own source
with one snippet replaced, compiled at patch time in the function's module.  An edit whose
snippet is no longer in the shipped source raises, so a change to the shipped function
cannot leave a mutant testing old code.
"""
from __future__ import annotations

import contextlib
import inspect
import pkgutil
import textwrap
from dataclasses import dataclass, replace
from functools import cached_property
from typing import Callable, Iterator
from unittest import mock

from promisecheck.encodings.layout import StateVars
from promisecheck.encodings.transition import Encoding, Selector
from promisecheck.model import executive
from promisecheck.model.scenario import Scenario
from promisecheck.model.state import Outcome, State

from . import crosschecks

EX = "promisecheck.model.executive"
ENC = "promisecheck.encodings.transition.Encoding"
FZ = "promisecheck.encodings.formula_z3"


class StaleMutant(AssertionError):
    """A source edit's snippet is not (exactly once) in the shipped function any more."""


def edited(target: str, old: str, new: str) -> Callable[[], Callable]:
    """A factory for the shipped function `target` with `old` replaced by `new` in its source."""
    def make() -> Callable:
        fn = pkgutil.resolve_name(target)
        src = textwrap.dedent(inspect.getsource(fn))
        if src.count(old) != 1:
            raise StaleMutant(f"{target}: {old!r} occurs {src.count(old)} times in the shipped "
                              "source, expected once; update the mutant")
        ns = dict(fn.__globals__)
        code = "from __future__ import annotations\n" + src.replace(old, new)
        exec(compile(code, f"<mutant of {target}>", "exec"), ns)  # noqa: S102 - test-only
        return ns[fn.__name__]
    return make


def wrapper(fn: Callable) -> Callable[[], Callable]:
    return lambda: fn


# The shipped functions the wrappers call, taken once at import (before any patch).
_effect_advance_time = executive.effect_advance_time
_effect_retract_goal = executive.EFFECTS["retract_goal"]
_effect_finish_action = executive.EFFECTS["finish_action"]
_next_event = Encoding.next_event
_effect_acquire_delayed = Encoding.effect_acquire_delayed


# ============================================================================ wrappers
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


def finish_skips_an_action(scn: Scenario, s: State, a: int) -> State:
    """effect_finish_action that advances the plan position by two."""
    out = _effect_finish_action(scn, s, a)
    return executive._set_goal(out, a, pos=out.agents[a].goal.pos + 1)  # BUG: the shipped effect's + 1 only


FORGOTTEN = "now"
"""The variable whose frame the frame mutant forgets."""


def next_event_one_late(self: Encoding, v: StateVars):
    """Encoding.next_event one second after the earliest event."""
    has, best = _next_event(self, v)
    return has, best + 1  # BUG: best


def acquire_delayed_keeps_token(self: Encoding, v: StateVars, a: int, sel: Selector):
    """Encoding.effect_acquire_delayed without the release of PROMISE-r in the handover."""
    u = _effect_acquire_delayed(self, v, a, sel)
    u.values = {name: e for name, e in u.values.items()
                if not name.startswith("owner_PROMISE-")}  # BUG
    return u


# ============================================================================ the table
@dataclass(frozen=True)
class Mutant:
    """One planted bug: what it patches (`target`, and `item` for a dispatch-table entry),
    the buggy function, the cross-check expected to catch it and where that check looks."""
    name: str
    description: str
    target: str
    make: Callable[[], Callable]
    check: str
    space: crosschecks.Space
    item: object = None

    @cached_property
    def new(self) -> Callable:
        """The buggy function (built once, when first applied)."""
        return self.make()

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


SEEDS = tuple(range(6))

MUTANTS: tuple[Mutant, ...] = (
    Mutant("promises-at-formulation", "promises active from COMMITTED, not from dispatch",
           f"{EX}.is_promising",
           edited(f"{EX}.is_promising", "return g.mode == Mode.DISPATCHED",
                  "return g.mode in (Mode.COMMITTED, Mode.DISPATCHED)"),
           "one_step_agreement", ("scenario3", SEEDS, 30)),
    Mutant("lock-kept-on-failure", "retract_goal of a FAILED goal does not release its locks",
           f"{EX}.EFFECTS", wrapper(retract_keeps_failed_locks),
           "trace_inclusion", ("failing-start", tuple(range(10)), 40), item="retract_goal"),
    Mutant("advance-time-one-late", "advance_time lands one second after the next event",
           f"{EX}.EFFECTS", wrapper(advance_time_one_late),
           "trace_inclusion", ("scenario3", SEEDS, 40), item="advance_time"),
    Mutant("urgency-ignores-start", "time advances while start_action is enabled",
           f"{EX}.time_may_advance",
           edited(f"{EX}.time_may_advance", "st.name in PROGRESS_STEPS",
                  "st.name in PROGRESS_STEPS and st.name != 'start_action'"),
           "one_step_agreement", ("scenario3", SEEDS, 30)),
    Mutant("promise-kept-on-failure", "a failed goal's promises are not withdrawn",
           f"{EX}._withdraw_promises",
           edited(f"{EX}._withdraw_promises", "if keep_all or", "if failed or keep_all or"),
           "one_step_agreement", ("failing-start", SEEDS, 30)),
    Mutant("plan-position-plus-two", "finish_action advances the plan position by two",
           f"{EX}.EFFECTS", wrapper(finish_skips_an_action),
           "one_step_agreement", ("scenario3", SEEDS, 30), item="finish_action"),
    Mutant("frame-forgets-now", f"the frame forgets `{FORGOTTEN}`: every step but advance_time "
           "leaves it unconstrained", f"{ENC}.next_value",
           edited(f"{ENC}.next_value", "return _select(writers, var)",
                  f"return _select(writers, var if name != {FORGOTTEN!r} "
                  "else z3.FreshConst(var.sort()))"),
           "one_step_agreement", ("scenario3", SEEDS, 30)),
    Mutant("timeout-guard-strict", "timeout_action guard now > waiting + timeout for >=",
           f"{ENC}.times_out",
           edited(f"{ENC}.times_out", "z3.UGT if strict else z3.UGE", "z3.UGT if strict else z3.UGT"),
           "one_step_agreement", ("bug-timeout-shorter-than-promise", SEEDS, 30)),
    Mutant("next-event-one-late", "the encoding's next event is one second late",
           f"{ENC}.next_event", wrapper(next_event_one_late),
           "trace_inclusion", ("scenario3", SEEDS, 40)),
    Mutant("deadlock-missing-disjunct", "deadlocked ignores that time can advance",
           f"{ENC}.deadlocked",
           edited(f"{ENC}.deadlocked", ", z3.Not(self.guard_advance_time(v)))", ")"),
           "catalogue_verdicts", ("scenario3", "deadlock_freedom", 14)),
    Mutant("handover-keeps-token", "acquire_delayed does not release PROMISE-r",
           f"{ENC}.effect_acquire_delayed", wrapper(acquire_delayed_keeps_token),
           "one_step_agreement", ("handover", SEEDS, 30)),
    Mutant("urgency-forgets-finish", "time advances while finish_action is enabled",
           f"{ENC}.urgent",
           edited(f"{ENC}.urgent", "for k in PROGRESS_STEPS",
                  "for k in PROGRESS_STEPS if k != 'finish_action'"),
           "one_step_agreement", ("scenario3", SEEDS, 30)),
    Mutant("cx-not-unswapped", "cx negation keeps From and Until in place",
           "promisecheck.model.formula._cx_node",
           edited("promisecheck.model.formula._cx_node", "return _swap(_cx_node(child, w))",
                  "p = _cx_node(child, w)\n            return Promised(not p.sat, p.from_, "
                  "p.until, p.from_goals, p.until_goals)"),
           "formula_agreement", "cx"),
    Mutant("z3-not-goal-maps", "z3 negation swaps From/Until but not their goal maps",
           f"{FZ}._swap",
           edited(f"{FZ}._swap", "p.until_goals, p.from_goals)", "p.from_goals, p.until_goals)"),
           "formula_agreement", "paper"),
    Mutant("z3-lookahead-closed", "z3 cx lookahead window F − now ≤ lt for < lt",
           f"{FZ}.z3_formulable",
           edited(f"{FZ}.z3_formulable", "z3.ULT(t - start, window)", "z3.ULE(t - start, window)"),
           "formula_agreement", "cx"),
    Mutant("grant-keeps-request", "grant_lock leaves the granted request pending",
           f"{EX}.EFFECTS",
           edited(f"{EX}.effect_grant_lock", "pending=g.pending - {r}, acquired",
                  "pending=g.pending, acquired"),
           "one_step_agreement", ("mutual-rejection", SEEDS, 30), item="grant_lock"),
    Mutant("reject-lock-forgotten", "the encoding's reject_lock does not remember the rejection",
           f"{ENC}.effect_reject_lock",
           edited(f"{ENC}.effect_reject_lock", "u[v.lrej[a]] = True", "u[v.lrej[a]] = v.lrej[a]"),
           "one_step_agreement", ("mutual-rejection", SEEDS, 30)),
    Mutant("til-deadline-exclusive", "a TIL exactly at a condition's deadline no longer "
           "breaks the plan (valid-at < now + deadline for <=)", f"{EX}.contradicts",
           edited("promisecheck.model.til.contradicts", "valid_at - now <= deadline",
                  "valid_at - now < deadline"),
           "one_step_agreement", ("til-door", SEEDS, 10)),
    Mutant("til-sign-flipped", "the encoding's TIL rule takes promises of the needed literal "
           "itself, not of its complement", f"{ENC}.til_breaks",
           edited(f"{ENC}.til_breaks", "if zp.negated != positive:", "if zp.negated == positive:"),
           "one_step_agreement", ("til-door", SEEDS, 10)),
    Mutant("release-on-reject-keeps-locks", "release_on_reject does not release what was won",
           f"{EX}.EFFECTS",
           edited(f"{EX}.effect_release_on_reject", "s = _release(s, a, g.acquired)",
                  "pass  # BUG: no release"),
           "one_step_agreement", ("mutual-rejection", SEEDS, 30), item="release_on_reject"),
    # latency (Options.latency > 0): the latent rows' urgency, the tick, expand_goal,
    # share_promises and the request time of lock answers, each layer in turn
    Mutant("latent-due-one-late", "a late answer is due one second after its deadline",
           f"{ENC}.due",
           edited(f"{ENC}.due", "z3.UGE(v.now, v.asked[a] + self.time(d))",
                  "z3.UGT(v.now, v.asked[a] + self.time(d))"),
           "one_step_agreement", ("latency", SEEDS, 30)),
    Mutant("latent-no-tick", "time jumps over the seconds in which a late answer may arrive",
           f"{EX}._event_times",
           edited(f"{EX}._event_times", "yield s.now + 1", "pass"),
           "one_step_agreement", ("latency", SEEDS, 30)),
    Mutant("expand-keeps-asked", "expand_goal leaves the plan request outstanding",
           f"{EX}.expand",
           edited(f"{EX}.expand", "plan=plan, asked_at=-1)", "plan=plan, asked_at=g.asked_at)"),
           "one_step_agreement", ("latency", SEEDS, 30)),
    Mutant("expand-guard-committed", "the encoding's expand_goal fires on COMMITTED goals",
           f"{ENC}.guard_expand_goal",
           edited(f"{ENC}.guard_expand_goal", "Mode.SELECTED", "Mode.COMMITTED"),
           "one_step_agreement", ("latency", SEEDS, 30)),
    Mutant("selected-commits-at-once", "the encoding commits a goal at selection despite latency",
           f"{ENC}.commit_values",
           edited(f"{ENC}.commit_values", "if o.latency > 0:", "if False:"),
           "one_step_agreement", ("latency", SEEDS, 30)),
    Mutant("share-keeps-asked", "share_promises leaves the replication outstanding",
           f"{ENC}.effect_share_promises",
           edited(f"{ENC}.effect_share_promises", "u[v.asked[a]] = self.w.none_time",
                  "u[v.asked[a]] = v.asked[a]"),
           "one_step_agreement", ("latency", SEEDS, 30)),
    Mutant("unshared-promises-visible", "other agents see promises before share_promises",
           f"{EX}.replicated",
           edited(f"{EX}.replicated", "or not sharing(s, p.goal.agent)", "or True"),
           "one_step_agreement", ("latency", SEEDS, 30)),
    Mutant("dispatch-shares-at-once", "the encoding's dispatch_goal replicates promises at once",
           f"{ENC}.effect_dispatch_goal",
           edited(f"{ENC}.effect_dispatch_goal", "z3.If(late, v.now, self.none_time())",
                  "self.none_time()"),
           "one_step_agreement", ("latency", SEEDS, 30)),
    Mutant("request-forgets-asked", "the encoding's request_locks does not record the time",
           f"{ENC}.effect_request_locks",
           edited(f"{ENC}.effect_request_locks", "u[v.asked[a]] = v.now",
                  "u[v.asked[a]] = self.w.none_time"),
           "one_step_agreement", ("latency-rejection", SEEDS, 30)),
    Mutant("first-answer-clears-asked", "the first lock answer clears the request time",
           f"{EX}._asked_after",
           edited(f"{EX}._asked_after", "return g.asked_at if g.pending - {r} else -1",
                  "return -1"),
           "one_step_agreement", ("latency-rejection", SEEDS, 30)),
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
