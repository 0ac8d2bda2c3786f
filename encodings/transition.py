"""The timed transition system in z3: initial state, one guard and one effect per row of the
step table (model/steps.py), and the transition relation built from them with one
step-selector per transition.

Each `guard_<step>` / `effect_<step>` pair mirrors `can_<step>` / `effect_<step>` in
model/executive.py.  An effect is a `Writes`: the variables it changes and their next
values; the frame of a step is every variable outside its write set.  Deadlock and time
advance are built from the same guards.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Iterator, Mapping

import z3

from promisecheck.encodings.formula_z3 import ZPromise, z3_formulable, z3_promised_times
from promisecheck.encodings.formula_z3 import z3_all as _and
from promisecheck.encodings.formula_z3 import z3_any as _or
from promisecheck.encodings.layout import (
    MONITOR_PREFIX,
    Layout,
    StateVars,
    Unsupported,
    Writes,
    encode_state,
    horizon_for_depth,
    state_equals,
)
from promisecheck.model.executive import initial_state, shares_late
from promisecheck.model.formula import Atom, GAnd, GAtom, GEq, GForall, GNode, GNot
from promisecheck.model.scenario import ActionInstance, Plan, Scenario, is_promise_token, promise_token
from promisecheck.model.state import Mode, Outcome, Phase, Step
from promisecheck.model.steps import BY_NAME, PROGRESS_STEPS, STEP_NAMES, STEPS, StepKind


def _select(cases: list[tuple[z3.BoolRef, z3.ExprRef]], default: z3.ExprRef) -> z3.ExprRef:
    out = default
    for cond, val in reversed(cases):
        out = z3.If(cond, val, out)
    return out


def _select_exclusive(cases: list[tuple[z3.BoolRef, z3.ExprRef]], default: z3.ExprRef) -> z3.ExprRef:
    """_select for pairwise exclusive conditions (one slot each): the cases that give the same
    value (z3's hash-consed terms, compared by id) share one If, and those that give the
    default none; with exclusive conditions the term means the same as _select's chain."""
    groups: dict[int, tuple[z3.ExprRef, list[z3.BoolRef]]] = {}
    skip = default.get_id()
    for cond, val in cases:
        if val.get_id() != skip:
            groups.setdefault(val.get_id(), (val, []))[1].append(cond)
    out = default
    for val, conds in reversed(list(groups.values())):
        out = z3.If(_or(conds), val, out)
    return out


def z3_holds(g: GNode, value: Callable[[Atom], z3.BoolRef]) -> z3.BoolRef:
    """Truth of a ground formula over z3 atom values (closed world)."""
    if isinstance(g, GAtom):
        return value(g.atom)
    if isinstance(g, GEq):
        return z3.BoolVal(g.a == g.b)
    if isinstance(g, GNot):
        return z3.Not(z3_holds(g.child, value))
    kids = [z3_holds(c, value) for c in g.children]
    return _and(kids) if isinstance(g, (GAnd, GForall)) else _or(kids)


@dataclass(frozen=True)
class Selector:
    """The choice made by transition i: step kind (its index in the step table), agent, and
    its argument (slot, duration, resource index; advance_time's target is the next `now`)."""
    kind: z3.BitVecRef
    who: z3.BitVecRef
    slot: z3.BitVecRef
    dur: z3.BitVecRef
    res: z3.BitVecRef

    def fields(self) -> tuple[z3.BitVecRef, ...]:
        return (self.kind, self.who, self.slot, self.dur, self.res)


ARG_FIELD: Mapping[str, str] = {"goal": "slot", "duration": "dur", "resource": "res"}
"""The selector field that carries each argument kind (advance_time's `to` is the next now)."""


@dataclass(frozen=True)
class ZActivePromise:
    """One promise an agent may hold, as z3 terms: `present` when it exists now (active and
    not expired), its sign, valid-at and do-not-invalidate flag, and its key and order in the
    executive's canonical promise order."""
    key: tuple
    present: z3.BoolRef
    negated: bool
    valid: z3.BitVecRef
    atom: Atom
    dni: z3.BoolRef
    order: tuple[int, int]
    members: tuple[tuple[int, int], ...] = ()   # the (slot, template) pairs it stands for


@dataclass(frozen=True)
class StepCase:
    """One (kind, agent) the selector can pick: the step's guard and its writes."""
    kind: StepKind
    agent: int | None
    guard: z3.BoolRef
    writes: Writes


class Encoding:
    """A scenario compiled to z3.  `sv(i)` are the variables of state i, `sel(i)` the selector
    of transition i (from state i to i+1).  Arithmetic is exact for states whose `now` is at
    most `max_now` (default: the scenario's horizon; `for_depth` derives it from a depth)."""

    def __init__(self, scn: Scenario, max_now: int | None = None,
                 on_build: Callable[[str, int, int], None] | None = None,
                 monitors: bool = True) -> None:
        self.scn = scn
        self.monitors = monitors
        """False: the cone of influence of every claim but promises_achieved — the transition
        leaves the `ach` history variables (about half of Xenonite's state variables)
        unconstrained after state 0, since no other claim, guard or effect reads them
        (properties/claims.py `needs_monitors`)."""
        self.on_build = on_build
        """Called as (what, done, total) while the transition is built (progress, budgets:
        it may raise to stop the build)."""
        self.lay = Layout(scn, max_now)
        self.lay.check_supported()
        self.w = self.lay.w
        self.n = len(scn.agents)
        self._sv: dict[int, StateVars] = {}
        self._sel: dict[int, Selector] = {}

    @classmethod
    def for_depth(cls, scn: Scenario, depth: int,
                  on_build: Callable[[str, int, int], None] | None = None) -> "Encoding":
        """An encoding whose times hold every state reachable in `depth` steps."""
        return cls(scn, horizon_for_depth(scn, depth), on_build)

    # ---------------------------------------------------------------------------- variables
    def sv(self, i: int) -> StateVars:
        if i not in self._sv:
            self._sv[i] = StateVars(self.lay, i)
        return self._sv[i]

    def sel(self, i: int) -> Selector:
        if i not in self._sel:
            w = self.w
            self._sel[i] = Selector(z3.BitVec(f"kind@{i}", w.kind), z3.BitVec(f"who@{i}", w.agent),
                                    z3.BitVec(f"arg_slot@{i}", w.slot),
                                    z3.BitVec(f"arg_dur@{i}", w.time),
                                    z3.BitVec(f"arg_res@{i}", w.res))
        return self._sel[i]

    def init(self, v: StateVars) -> z3.BoolRef:
        """The initial-state predicate: exactly the executive's initial state."""
        return state_equals(v, encode_state(self.lay, initial_state(self.scn)))

    def time(self, t: int) -> z3.BitVecRef:
        """A time constant; Unsupported when it does not fit below the "no time" value."""
        if not 0 <= t < self.w.none_time:
            raise Unsupported(f"time constant {t} does not fit the encoding's {self.w.time}-bit times")
        return z3.BitVecVal(t, self.w.time)

    def none_time(self) -> z3.BitVecRef:
        return z3.BitVecVal(self.w.none_time, self.w.time)

    def small(self, x: int, like: z3.BitVecRef | int) -> z3.BitVecRef:
        """A constant of the width of `like` (a variable, or a width): a count or a code; an
        error if it does not fit."""
        width = like if isinstance(like, int) else like.size()
        if not 0 <= x < (1 << width):
            raise Unsupported(f"{x} does not fit {width} bits")
        return z3.BitVecVal(x, width)

    # ---------------------------------------------------------------------------- views
    def atom_value(self, v: StateVars, a: int | None) -> Callable[[Atom], z3.BoolRef]:
        scn = self.scn
        static = scn.static if a is None else scn.agent_static[a]

        def value(x: Atom) -> z3.BoolRef:
            if x in v.fact:
                return v.fact[x]
            if a is not None and x in v.local[a]:
                return v.local[a][x]
            return z3.BoolVal(x in static)
        return value

    def literal(self, v: StateVars, a: int, atom: Atom, negated: bool) -> z3.BoolRef:
        """The literal is in effect in agent a's view."""
        x = self.atom_value(v, a)(atom)
        return z3.Not(x) if negated else x

    def live(self, v: StateVars, a: int) -> z3.BoolRef:
        return z3.And(z3.Not(v.ended), v.phase[a] != int(Phase.STALLED))

    def goal_in(self, v: StateVars, a: int, mode: Mode) -> z3.BoolRef:
        return z3.And(self.live(v, a), v.has_goal[a], v.gmode[a] == int(mode))

    def at_slot(self, v: StateVars, a: int, s: int) -> z3.BoolRef:
        return v.gslot[a] == s

    def promising(self, v: StateVars, b: int) -> z3.BoolRef:
        """executive.is_promising: DISPATCHED (planted bug: COMMITTED too)."""
        modes = [v.gmode[b] == int(Mode.DISPATCHED)]
        if self.scn.options.bug_promises_at_formulation:
            modes.append(v.gmode[b] == int(Mode.COMMITTED))
        return z3.And(v.has_goal[b], _or(modes))

    def anchor(self, v: StateVars, b: int) -> z3.BitVecRef:
        """executive.promise_anchor: cx anchors at formulation, paper at dispatch."""
        if self.scn.options.semantics == "cx":
            return v.gfat[b]
        return z3.If(v.gdat[b] == self.none_time(), v.gfat[b], v.gdat[b])

    def stands(self, v: StateVars, b: int, valid: z3.BitVecRef) -> z3.BoolRef:
        """executive.promise_stands: now ≤ valid-at, or (by-promiser expiry) b is stalled."""
        alive = z3.UGE(valid, v.now)
        if self.scn.options.promise_expiry != "by-promiser":
            return alive
        return z3.Or(alive, v.phase[b] == int(Phase.STALLED))

    def survives_goal(self, dni: bool) -> bool:
        """A do-not-invalidate promise outlives its goal (cx only; the paper has none)."""
        return dni and self.scn.options.semantics == "cx"

    # ---------------------------------------------------------------------------- promises
    def current_promises(self, v: StateVars, b: int) -> list[ZActivePromise]:
        """executive.goal_promises of b's goal: one record per (atom, sign, j-th template on
        it in the slot), whichever of b's slots the goal is at."""
        key = ("curp", b)
        if key in v.cache:
            return v.cache[key]
        scn = self.scn
        groups: dict[tuple[Atom, bool, int], list[tuple[int, int]]] = {}
        for s in scn.agent_slots[b]:
            seen: dict[tuple[Atom, bool], int] = {}
            for k, t in enumerate(scn.slots[s].promises):
                j = seen.get((t.atom, t.negated), 0)
                seen[(t.atom, t.negated)] = j + 1
                groups.setdefault((t.atom, t.negated, j), []).append((s, k))
        out = []
        base = self.promising(v, b) if scn.options.use_promises else z3.BoolVal(False)
        for (atom, neg, j), members in sorted(groups.items(), key=lambda kv: min(kv[1])):
            here = _or(self.at_slot(v, b, s) for s, _ in members)
            tmpl = [(self.at_slot(v, b, s), scn.slots[s].promises[k]) for s, k in members]
            valid = self.anchor(v, b) + _select([(c, self.time(t.offset)) for c, t in tmpl],
                                                self.time(0))
            dni = _or(z3.And(c, z3.BoolVal(t.dni)) for c, t in tmpl)
            out.append(ZActivePromise(("cur", b, atom, neg, j), z3.And(base, here, self.stands(v, b, valid)),
                                      neg, valid, atom, dni, (min(members)[0], j), tuple(members)))
        v.cache[key] = out
        return out

    def orphan_promises(self, v: StateVars, b: int) -> list[ZActivePromise]:
        """b's orphans: promises that outlived their goal, while not expired."""
        out = []
        for (s, k), (p, valid, _) in v.orphan[b].items():
            t = self.scn.slots[s].promises[k]
            out.append(ZActivePromise(("orph", b, s, k), z3.And(p, self.stands(v, b, valid)), t.negated,
                                      valid, t.atom, z3.BoolVal(t.dni), (s, k), ((s, k),)))
        return out

    def all_promises(self, v: StateVars, b: int) -> list[ZActivePromise]:
        """executive.promises of agent b, in the canonical order: its goal's, then orphans."""
        return sorted(self.current_promises(v, b), key=lambda e: e.order) + self.orphan_promises(v, b)

    def promises_for(self, v: StateVars, a: int) -> Callable[[Atom], list[ZPromise]]:
        """Promises agent `a` sees on an atom, in the executive's canonical order: per agent,
        its goal's promises by template, then its orphans by slot and template."""
        key = ("pf", a)
        if key in v.cache:
            return v.cache[key]
        o = self.scn.options
        table: dict[Atom, list[ZPromise]] = {}
        if o.use_promises:
            agents = range(self.n) if o.replicate_promises else [a]
            for b in agents:
                for p in self.all_promises(v, b):
                    present = p.present
                    if b != a and p.key[0] == "cur" and o.latency > 0:   # executive.replicated
                        present = z3.And(present, z3.Not(self.sharing(v, b)))
                    table.setdefault(p.atom, []).append(ZPromise(p.key, present, p.negated, p.valid))
        fn = lambda x: table.get(x, [])  # noqa: E731
        v.cache[key] = fn
        return fn

    def sharing(self, v: StateVars, b: int) -> z3.BoolRef:
        """executive.sharing: b's DISPATCHED goal's promises have not reached the others yet."""
        return z3.And(self.goal_in_mode(v, b, Mode.DISPATCHED), v.asked[b] != self.none_time())

    def goal_in_mode(self, v: StateVars, b: int, mode: Mode) -> z3.BoolRef:
        """b has a goal in `mode` (live or not, unlike goal_in)."""
        return z3.And(v.has_goal[b], v.gmode[b] == int(mode))

    def slot_promised(self, v: StateVars, a: int, s: int):
        key = ("sp", a, s)
        if key not in v.cache:
            slot = self.scn.slots[s]
            v.cache[key] = z3_promised_times(slot.precondition, self.atom_value(v, a),
                                             self.promises_for(v, a), v.now,
                                             self.scn.options.semantics,
                                             shared=v.cache.setdefault(("zpt", a), {}))
        return v.cache[key]

    def passes(self, v: StateVars, a: int, s: int) -> z3.BoolRef:
        """executive.passes_formulation for slot s."""
        key = ("pass", a, s)
        if key not in v.cache:
            slot = self.scn.slots[s]
            o = self.scn.options
            test = z3_formulable(self.slot_promised(v, a, s), v.now, slot.lookahead, o.semantics,
                                 o.use_promises)
            if slot.binding is not None:
                test = z3.And(z3_holds(slot.binding, self.atom_value(v, a)), test)
            v.cache[key] = test
        return v.cache[key]

    # ---------------------------------------------------------------------------- plan
    def plan_cases(self, a: int) -> list[tuple[int, int, int, ActionInstance]]:
        return [(s, vi, p, act) for s in self.scn.agent_slots[a]
                for vi, plan in enumerate(self.scn.slots[s].plans)
                for p, act in enumerate(plan.actions)]

    def at_action(self, v: StateVars, a: int, s: int, vi: int, p: int) -> z3.BoolRef:
        key = ("at", a, s, vi, p)
        if key not in v.cache:
            v.cache[key] = z3.And(v.gslot[a] == s, v.variant[a] == vi, v.pos[a] == p)
        return v.cache[key]

    def plan_len(self, v: StateVars, a: int) -> z3.BitVecRef:
        pos = v.pos[a]
        cases = [(z3.And(v.gslot[a] == s, v.variant[a] == vi), self.small(len(plan.actions), pos))
                 for s in self.scn.agent_slots[a] for vi, plan in enumerate(self.scn.slots[s].plans)]
        return _select(cases, self.small(0, pos))

    def current(self, v: StateVars, a: int, prop: Callable[[ActionInstance], z3.ExprRef],
                default: z3.ExprRef, name: str | None = None) -> z3.ExprRef:
        """A property of the goal's next action (by slot, plan variant and position); a `name`
        caches it per state."""
        key = ("cur", a, name)
        if name is not None and key in v.cache:
            return v.cache[key]
        out = _select([(self.at_action(v, a, s, vi, p), prop(act))
                       for s, vi, p, act in self.plan_cases(a)], default)
        if name is not None:
            v.cache[key] = out
        return out

    def duration_bounds(self, v: StateVars, a: int) -> tuple[z3.BitVecRef, z3.BitVecRef]:
        lo = self.current(v, a, lambda act: self.time(act.duration[0]), self.time(0), "lo")
        hi = self.current(v, a, lambda act: self.time(act.duration[1]), self.time(0), "hi")
        return lo, hi

    def cond_holds(self, v: StateVars, a: int) -> z3.BoolRef:
        key = ("cond", a)
        if key not in v.cache:
            val = self.atom_value(v, a)
            by_act: dict[str, z3.BoolRef] = {}
            cases = []
            for s, vi, p, act in self.plan_cases(a):
                k = str(act.action)
                if k not in by_act:
                    by_act[k] = z3_holds(act.condition, val)
                cases.append(z3.And(self.at_action(v, a, s, vi, p), by_act[k]))
            v.cache[key] = _or(cases)
        return v.cache[key]

    def waiting_action(self, v: StateVars, a: int) -> z3.BoolRef:
        return z3.And(self.goal_in(v, a, Mode.DISPATCHED), z3.Not(v.running[a]),
                      z3.ULT(v.pos[a], self.plan_len(v, a)))

    def ended_action(self, v: StateVars, a: int) -> z3.BoolRef:
        return z3.And(self.goal_in(v, a, Mode.DISPATCHED), v.running[a], z3.UGE(v.now, v.ends_at[a]),
                      z3.ULT(v.pos[a], self.plan_len(v, a)))

    def timeout_of(self, v: StateVars, a: int) -> tuple[z3.BoolRef, z3.BitVecRef]:
        has = self.current(v, a, lambda act: z3.BoolVal(act.pending_timeout is not None),
                           z3.BoolVal(False), "has_timeout")
        t = self.current(v, a, lambda act: self.time(act.pending_timeout or 0), self.time(0), "timeout")
        return has, t

    def times_out(self, v: StateVars, a: int, strict: bool) -> z3.BoolRef:
        """The pending action waits with a false precondition at (strict: past) its timeout."""
        has, t = self.timeout_of(v, a)
        due = (z3.UGT if strict else z3.UGE)(v.now, v.waiting[a] + t)
        return z3.And(self.waiting_action(v, a), has, due, z3.Not(self.cond_holds(v, a)))

    # ============================================================================ guards
    def guard_end_scenario(self, v: StateVars) -> z3.BoolRef:
        return z3.And(z3.Not(v.ended), z3_holds(self.scn.end_condition, self.atom_value(v, None)))

    def guard_formulate_goals(self, v: StateVars, a: int, s: int) -> z3.BoolRef:
        return z3.And(self.live(v, a), v.phase[a] == int(Phase.FORMULATING), self.passes(v, a, s))

    def guard_retry_next_child(self, v: StateVars, a: int, s: int) -> z3.BoolRef:
        return z3.And(self.live(v, a), v.phase[a] == int(Phase.RETRYING), v.cand[a][s])

    def guard_expand_goal(self, v: StateVars, a: int) -> z3.BoolRef:
        return self.goal_in(v, a, Mode.SELECTED)

    def guard_share_promises(self, v: StateVars, a: int) -> z3.BoolRef:
        return z3.And(self.live(v, a), self.sharing(v, a))

    def untried(self, v: StateVars, a: int) -> z3.BoolRef:
        """executive._untried: COMMITTED, nothing acquired, asked for or rejected."""
        rs = self.scn.resources
        return z3.And(self.goal_in(v, a, Mode.COMMITTED), z3.Not(_or(v.acq[a][r] for r in rs)),
                      z3.Not(_or(v.pend[a][r] for r in rs)), z3.Not(v.lrej[a]))

    def guard_request_locks(self, v: StateVars, a: int) -> z3.BoolRef:
        rs = self.scn.resources
        return z3.And(self.untried(v, a), _or(v.req[a][r] for r in rs),
                      _and(z3.Implies(v.req[a][r], v.owner[r] == self.n) for r in rs))

    def guard_reject_goal(self, v: StateVars, a: int) -> z3.BoolRef:
        rs = self.scn.resources
        return z3.And(self.untried(v, a), _or(z3.And(v.req[a][r], v.owner[r] != self.n) for r in rs))

    def guard_grant_lock(self, v: StateVars, a: int, r: str) -> z3.BoolRef:
        return z3.And(self.goal_in(v, a, Mode.COMMITTED), v.pend[a][r], v.owner[r] == self.n)

    def guard_reject_lock(self, v: StateVars, a: int, r: str) -> z3.BoolRef:
        return z3.And(self.goal_in(v, a, Mode.COMMITTED), v.pend[a][r], v.owner[r] != self.n)

    def guard_release_on_reject(self, v: StateVars, a: int) -> z3.BoolRef:
        return z3.And(self.goal_in(v, a, Mode.COMMITTED), v.lrej[a],
                      z3.Not(_or(v.pend[a][r] for r in self.scn.resources)))

    def guard_dispatch_goal(self, v: StateVars, a: int) -> z3.BoolRef:
        return z3.And(self.goal_in(v, a, Mode.COMMITTED),
                      _and(z3.Implies(v.req[a][r], v.acq[a][r]) for r in self.scn.resources))

    def guard_finish_action(self, v: StateVars, a: int) -> z3.BoolRef:
        return self.ended_action(v, a)

    def guard_fail_action(self, v: StateVars, a: int) -> z3.BoolRef:
        may_fail = self.current(v, a, lambda act: z3.BoolVal(act.may_fail), z3.BoolVal(False),
                                "may_fail")
        return z3.And(self.ended_action(v, a), may_fail)

    def guard_timeout_action(self, v: StateVars, a: int) -> z3.BoolRef:
        return self.times_out(v, a, strict=False)

    def guard_complete_goal(self, v: StateVars, a: int) -> z3.BoolRef:
        return z3.And(self.goal_in(v, a, Mode.DISPATCHED), z3.Not(v.running[a]),
                      z3.UGE(v.pos[a], self.plan_len(v, a)))

    def guard_retract_goal(self, v: StateVars, a: int) -> z3.BoolRef:
        return self.goal_in(v, a, Mode.FINISHED)

    def guard_reformulate_maintain(self, v: StateVars, a: int) -> z3.BoolRef:
        wait = self.time(self.scn.options.reformulate_after)
        return z3.And(self.live(v, a), v.phase[a] == int(Phase.CYCLE_WAIT),
                      z3.UGT(v.now, v.cycle_start[a] + wait))

    def guard_acquire_delayed(self, v: StateVars, a: int, r: str) -> z3.BoolRef:
        if r not in v.delayed[a]:   # a PROMISE-r token is never delayed
            return z3.BoolVal(False)
        free = z3.BoolVal(True) if self.scn.options.bug_take_delayed_resource else v.owner[r] == self.n
        return z3.And(self.goal_in(v, a, Mode.DISPATCHED), v.delayed[a][r], z3.Not(v.acq[a][r]), free)

    def guard_start_action(self, v: StateVars, a: int, d: z3.BitVecRef) -> z3.BoolRef:
        lo, hi = self.duration_bounds(v, a)
        return z3.And(self.waiting_action(v, a), z3.ULE(lo, d), z3.ULE(d, hi), self.cond_holds(v, a))

    def guard_stall_agent(self, v: StateVars, a: int) -> z3.BoolRef:
        return z3.And(self.goal_in(v, a, Mode.DISPATCHED), z3.BoolVal(self.scn.spec.agents[a].may_stall))

    def guard_advance_time(self, v: StateVars) -> z3.BoolRef:
        has, _ = self.next_event(v)
        return z3.And(z3.Not(v.ended), has, z3.Not(self.urgent(v)))

    # ---------------------------------------------------------------------------- arguments
    def guard_of(self, v: StateVars, kind: StepKind, a: int | None, arg: object = None) -> z3.BoolRef:
        """The row's guard at one argument value (the executive's GUARDS[kind] twin)."""
        args = (() if kind.scope == "global" else (a,)) + (() if kind.arg is None or kind.arg == "to"
                                                           else (arg,))
        return getattr(self, f"guard_{kind.name}")(v, *args)

    def any_enabled(self, v: StateVars, kind: StepKind, a: int | None) -> z3.BoolRef:
        """Some choice of the row (by agent `a`) is enabled: built from the step's own guard."""
        if kind.arg in ("goal", "resource"):
            return _or(self._guard_ticked(v, kind, a, x) for x, _ in self._choices(kind, a))
        if kind.arg == "duration":
            return self.guard_of(v, kind, a, self.duration_bounds(v, a)[0])
        return self.guard_of(v, kind, a)

    def _choices(self, kind: StepKind, a: int | None) -> list[tuple[object, int]]:
        """(guard argument, selector value) pairs of a finite argument."""
        if kind.arg == "goal":
            return [(s, s) for s in self.scn.agent_slots[a]]
        return [(r, i) for i, r in enumerate(self.scn.resources)]

    def guard_for(self, v: StateVars, kind: StepKind, a: int | None, sel: Selector) -> z3.BoolRef:
        """The row's guard at the selector's argument."""
        if kind.arg in ("goal", "resource"):
            field = getattr(sel, ARG_FIELD[kind.arg])
            return _or(z3.And(field == i, self._guard_ticked(v, kind, a, x))
                       for x, i in self._choices(kind, a))
        if kind.arg == "duration":
            return self.guard_of(v, kind, a, sel.dur)
        return self.guard_of(v, kind, a)

    def _guard_ticked(self, v: StateVars, kind: StepKind, a: int | None, x: object) -> z3.BoolRef:
        """guard_of, telling `on_build` first (a slot's guard can take long to build)."""
        if self.on_build is not None:
            what = self.scn.slots[x].name if kind.arg == "goal" else x
            self.on_build(f"{kind.name} {what}", -1, -1)
        return self.guard_of(v, kind, a, x)

    def urgent(self, v: StateVars) -> z3.BoolRef:
        """Some urgent (progress) step is enabled and due."""
        key = ("urgent",)
        if key not in v.cache:
            v.cache[key] = _or(z3.And(self.any_enabled(v, BY_NAME[k], a), self.due(v, BY_NAME[k], a))
                               for k in PROGRESS_STEPS for a in self._agents(BY_NAME[k]))
        return v.cache[key]

    def due(self, v: StateVars, kind: StepKind, a: int | None) -> z3.BoolRef:
        """executive.is_due: a latent row holds time back only once now ≥ asked + latency (or
        nothing is asked); every other row, and every row with latency 0, always."""
        d = self.scn.options.latency
        if not kind.latent or d == 0:
            return z3.BoolVal(True)
        return z3.Or(v.asked[a] == self.none_time(), z3.UGE(v.now, v.asked[a] + self.time(d)))

    def _agents(self, kind: StepKind) -> Iterator[int | None]:
        return iter([None]) if kind.scope == "global" else iter(range(self.n))

    # ---------------------------------------------------------------------------- time
    def event_times(self, v: StateVars) -> list[tuple[z3.BoolRef, z3.BitVecRef]]:
        """executive._event_times: (present, time) candidates."""
        o = self.scn.options
        shift = 1 if o.semantics == "cx" else 0
        formulating = _or(v.phase[a] == int(Phase.FORMULATING) for a in range(self.n))
        out: list[tuple[z3.BoolRef, z3.BitVecRef]] = []
        proms = [p for b in range(self.n) for p in self.all_promises(v, b)]
        for p in proms:
            out.append((p.present, p.valid + 1))
            for lt in self.scn.lookaheads:
                opens = z3.UGT(p.valid + shift, v.now + self.time(lt))
                out.append((z3.And(p.present, formulating, opens), p.valid + shift - self.time(lt)))
        for a in range(self.n):
            notst = v.phase[a] != int(Phase.STALLED)
            out.append((z3.And(notst, v.phase[a] == int(Phase.CYCLE_WAIT)),
                        v.cycle_start[a] + self.time(o.reformulate_after + 1)))
            if o.latency > 0:   # a late answer may arrive in any second up to its deadline
                asking = v.asked[a] != self.none_time()
                out.append((z3.And(notst, v.has_goal[a], asking), v.now + self.time(1)))
            disp = z3.And(notst, v.has_goal[a], v.gmode[a] == int(Mode.DISPATCHED))
            out.append((z3.And(disp, v.running[a]), v.ends_at[a]))
            has, t = self.timeout_of(v, a)
            pending = z3.And(disp, z3.Not(v.running[a]), z3.ULT(v.pos[a], self.plan_len(v, a)), has)
            out.append((pending, v.waiting[a] + t))
        return out

    def next_event(self, v: StateVars) -> tuple[z3.BoolRef, z3.BitVecRef]:
        key = ("next",)
        if key not in v.cache:
            has, best = z3.BoolVal(False), self.time(0)
            for p, t in self.event_times(v):
                ok = z3.And(p, z3.UGT(t, v.now))
                best = z3.If(ok, z3.If(has, z3.If(z3.ULT(t, best), t, best), t), best)
                has = z3.Or(has, ok)
            v.cache[key] = (z3.simplify(has), best)
        return v.cache[key]

    def deadlocked(self, v: StateVars) -> z3.BoolRef:
        """Not final, and no step but stall_agent can fire: executive.is_deadlocked."""
        return z3.And(z3.Not(v.ended), z3.Not(self.urgent(v)), z3.Not(self.guard_advance_time(v)))

    # ============================================================================ effects
    def clear_goal(self, v: StateVars, a: int) -> Writes:
        """The goal's variables back to their canonical 'no goal' values."""
        u = Writes(v)
        u[v.has_goal[a]] = u[v.gpb[a]] = u[v.running[a]] = False
        for var in (v.gslot, v.gmode, v.gout, v.gfat, v.gdat, v.gpfrom, v.variant, v.pos,
                    v.ends_at, v.waiting, v.asked):
            u[var[a]] = 0
        for c in range(self.n):
            u[v.from_cur[a][c]] = False
            u[v.from_slot[a][c]] = u[v.from_fat[a][c]] = 0
        for r in self.scn.resources:
            u[v.req[a][r]] = u[v.acq[a][r]] = u[v.pend[a][r]] = False
        for r in self.lay.base_resources:
            u[v.delayed[a][r]] = False
        u[v.lrej[a]] = False
        for var in v.ach[a].values():
            u[var] = False
        return u

    def monitor(self, v: StateVars, w: StateVars, a: int, key: tuple[int, int]) -> z3.BoolRef:
        """executive.note_achieved for template k of slot s on the step v → w: the goal is the
        same in both, the promise exists in v with its literal in effect in a's view, and
        v.now ≤ valid-at, w.now > made (the anchor), made < valid-at."""
        s, k = key
        t = self.scn.slots[s].promises[k]
        if not self.scn.options.use_promises:
            return z3.BoolVal(False)
        same = z3.And(v.has_goal[a], w.has_goal[a], v.gslot[a] == w.gslot[a], v.gfat[a] == w.gfat[a])
        made = self.anchor(v, a)
        valid = made + self.time(t.offset)
        return z3.And(same, self.promising(v, a), v.gslot[a] == s, self.stands(v, a, valid),
                      self.literal(v, a, t.atom, t.negated), z3.ULE(v.now, valid),
                      z3.UGT(w.now, made), z3.BoolVal(t.offset > 0))

    def commit_values(self, v: StateVars, a: int, s: int, fat: z3.BitVecRef) -> Writes:
        """executive.commit for slot s: required, delayed, plan variant, from-goals."""
        scn, o = self.scn, self.scn.options
        slot = scn.slots[s]
        zp = self.slot_promised(v, a, s)
        fg = {b: _or(c for k, c in zp.from_goals.items() if k[0] == "cur" and k[1] == b)
              for b in range(self.n)}
        current = {b: z3.And(z3.Not(zp.sat), fg[b], self.promising(v, b)) for b in range(self.n)}
        u = Writes(v)
        u[v.has_goal[a]], u[v.gslot[a]], u[v.gfat[a]] = True, s, fat
        u[v.gdat[a]] = u[v.ends_at[a]] = u[v.waiting[a]] = u[v.asked[a]] = self.w.none_time
        u[v.gpb[a]] = z3.Not(zp.sat)
        u[v.gpfrom[a]] = z3.If(z3.Or(zp.sat, z3.Not(zp.from_.has)), self.none_time(), zp.from_.t)
        u[v.pos[a]], u[v.running[a]] = 0, False
        for b in range(self.n):
            u[v.from_cur[a][b]] = current[b]
            u[v.from_slot[a][b]] = z3.If(current[b], v.gslot[b], self.small(0, v.gslot[b]))
            u[v.from_fat[a][b]] = z3.If(current[b], v.gfat[b], self.time(0))
        delayed = {}
        for r in self.lay.base_resources:
            held = _or(z3.And(current[b], self.slot_needs(v, b, r)) for b in range(self.n))
            delayed[r] = (z3.And(z3.Not(zp.sat), held) if o.promise_resources and r in slot.resources
                          else z3.BoolVal(False))
            u[v.delayed[a][r]] = delayed[r]
        for r in scn.resources:
            u[v.req[a][r]] = self._required(r, slot.resources, delayed)
            u[v.acq[a][r]] = u[v.pend[a][r]] = False
        u[v.lrej[a]] = False
        for var in v.ach[a].values():
            u[var] = False
        if o.latency > 0:   # SELECTED: the plan is asked for now and arrives by expand_goal
            u[v.gmode[a]], u[v.gout[a]] = int(Mode.SELECTED), int(Outcome.UNKNOWN)
            u[v.variant[a]], u[v.asked[a]] = self.w.no_plan, v.now
        else:
            self._commit_plan(v, a, slot, u)
        return u

    def _commit_plan(self, v: StateVars, a: int, slot, u: Writes) -> None:
        """The first plan-library entry whose `when` holds and that no TIL breaks
        (executive.choose_plan); with none, planning fails: FINISHED FAILED."""
        val = self.atom_value(v, a)
        ok, variant = z3.BoolVal(False), self.small(0, v.variant[a])
        for vi, plan in reversed(list(enumerate(slot.plans))):
            when = z3.BoolVal(True) if plan.when is None else z3_holds(plan.when, val)
            when = z3.And(when, z3.Not(self.til_breaks(v, a, plan)))
            variant = z3.If(when, self.small(vi, v.variant[a]), variant)
            ok = z3.Or(when, ok)
        u[v.variant[a]] = z3.If(ok, variant, self.small(self.w.no_plan, v.variant[a]))
        u[v.gmode[a]] = z3.If(ok, self.small(int(Mode.COMMITTED), v.gmode[a]),
                              self.small(int(Mode.FINISHED), v.gmode[a]))
        u[v.gout[a]] = z3.If(ok, self.small(int(Outcome.UNKNOWN), v.gout[a]),
                             self.small(int(Outcome.FAILED), v.gout[a]))

    def til_breaks(self, v: StateVars, a: int, plan: Plan) -> z3.BoolRef:
        """executive.til_breaks: a promise agent a sees (promises_for, the TILs of its
        planning problem) has the complement of a needed literal at valid-at ≤ now + deadline
        (model/til.py).  valid-at < now (a stalled promiser's) is due, so it breaks too."""
        out = []
        for atom, positive, deadline in plan.til_needs:
            for zp in self.promises_for(v, a)(atom):
                if zp.negated != positive:
                    continue
                soon = (z3.BoolVal(True) if deadline >= 1 << self.w.time
                        else z3.ULE(zp.valid_at - v.now, self.small(deadline, self.w.time)))
                out.append(z3.And(zp.present, z3.Or(z3.ULT(zp.valid_at, v.now), soon)))
        return _or(out)

    def slot_needs(self, v: StateVars, b: int, r: str) -> z3.BoolRef:
        """b's goal slot is one whose goal class needs resource r."""
        key = ("needs", b, r)
        if key not in v.cache:
            v.cache[key] = _or(v.gslot[b] == t for t in self.scn.agent_slots[b]
                               if r in self.scn.slots[t].resources)
        return v.cache[key]

    def _required(self, r: str, base: tuple[str, ...], delayed: Mapping[str, z3.BoolRef]) -> z3.BoolRef:
        """executive.required_resources, one resource at a time."""
        o = self.scn.options
        if not o.promise_resources:
            return z3.BoolVal(r in base)
        if is_promise_token(r):
            x = r[len("PROMISE-"):]
            if x not in base:
                return z3.BoolVal(False)
            return z3.BoolVal(True) if o.semantics == "cx" else delayed[x]
        return z3.Not(delayed[r]) if r in base else z3.BoolVal(False)

    def _commit_for(self, v: StateVars, a: int, slot_sel: z3.BitVecRef, fat: z3.BitVecRef) -> Writes:
        """commit_values with the slot chosen by the selector (an ite over the agent's slots).
        Built once per agent and selector (formulate_goals and retry_next_child differ only in
        the formulation time `fat`, written last)."""
        key = ("commit_for", a, slot_sel.get_id())
        if key not in v.cache:
            per = {s: self.commit_values(v, a, s, fat) for s in self.scn.agent_slots[a]}
            chosen = Writes(v)
            if per:
                slots = list(per)
                for name in sorted(per[slots[-1]].names()):
                    cases = [(slot_sel == s, per[s].values[name]) for s in slots[:-1]]
                    chosen.values[name] = _select_exclusive(cases, per[slots[-1]].values[name])
            v.cache[key] = chosen
        out = Writes(v).update(v.cache[key])
        if self.scn.agent_slots[a]:
            out[v.gfat[a]] = fat
        return out

    def effect_expand_goal(self, v: StateVars, a: int, sel: Selector) -> Writes:
        """executive.effect_expand_goal: the plan of the goal's slot in a's view now
        (_commit_plan, an ite over a's slots); nothing is asked any more."""
        per = {}
        for s in self.scn.agent_slots[a]:
            per[s] = Writes(v)
            self._commit_plan(v, a, self.scn.slots[s], per[s])
        u = Writes(v)
        if per:
            slots = list(per)
            for name in sorted(per[slots[-1]].names()):
                cases = [(v.gslot[a] == s, per[s].values[name]) for s in slots[:-1]]
                u.values[name] = _select_exclusive(cases, per[slots[-1]].values[name])
        u[v.asked[a]] = self.w.none_time
        return u

    def effect_end_scenario(self, v: StateVars, sel: Selector) -> Writes:
        u = Writes(v)
        u[v.ended] = True
        for a in range(self.n):
            u.update(self.clear_goal(v, a))
            for t in self.scn.agent_slots[a]:
                u[v.cand[a][t]] = False
            for flag, valid, fat in v.orphan[a].values():
                u[flag], u[valid], u[fat] = False, 0, 0
        for r in self.scn.resources:
            u[v.owner[r]] = self.n
        return u

    def effect_formulate_goals(self, v: StateVars, a: int, sel: Selector) -> Writes:
        u = self._commit_for(v, a, sel.slot, v.now)
        for t in self.scn.agent_slots[a]:
            u[v.cand[a][t]] = z3.And(self.passes(v, a, t), sel.slot != t)
        u[v.phase[a]] = int(Phase.ACTIVE)
        u[v.burst_at[a]] = v.now
        return u

    def effect_retry_next_child(self, v: StateVars, a: int, sel: Selector) -> Writes:
        fat = z3.If(v.burst_at[a] == self.none_time(), v.now, v.burst_at[a])
        u = self._commit_for(v, a, sel.slot, fat)
        for t in self.scn.agent_slots[a]:
            u[v.cand[a][t]] = z3.And(v.cand[a][t], sel.slot != t)
        u[v.phase[a]] = int(Phase.ACTIVE)
        return u

    def effect_request_locks(self, v: StateVars, a: int, sel: Selector) -> Writes:
        """Per-mutex: every required mutex asked for; atomic: every one acquired."""
        u = Writes(v)
        if self.scn.options.locks == "per-mutex" and self.scn.options.latency > 0:
            u[v.asked[a]] = v.now
        for r in self.scn.resources:
            if self.scn.options.locks == "per-mutex":
                u[v.pend[a][r]] = v.req[a][r]
                continue
            u[v.owner[r]] = z3.If(v.req[a][r], self.small(a, v.owner[r]), v.owner[r])
            u[v.acq[a][r]] = v.req[a][r]
        return u

    def effect_grant_lock(self, v: StateVars, a: int, sel: Selector) -> Writes:
        """executive.effect_grant_lock: the selected mutex is locked for a and acquired."""
        u = Writes(v)
        for i, r in enumerate(self.scn.resources):
            this = sel.res == i
            u[v.owner[r]] = z3.If(this, self.small(a, v.owner[r]), v.owner[r])
            u[v.acq[a][r]] = z3.Or(this, v.acq[a][r])
            u[v.pend[a][r]] = z3.And(z3.Not(this), v.pend[a][r])
        u[v.asked[a]] = self.asked_after(v, a, sel)
        return u

    def asked_after(self, v: StateVars, a: int, sel: Selector) -> z3.BitVecRef:
        """executive._asked_after: the request time stays while another answer is pending."""
        rest = _or(z3.And(sel.res != i, v.pend[a][r]) for i, r in enumerate(self.scn.resources))
        return z3.If(rest, v.asked[a], self.none_time())

    def effect_reject_lock(self, v: StateVars, a: int, sel: Selector) -> Writes:
        """executive.effect_reject_lock: the request is answered; the goal remembers it lost."""
        u = Writes(v)
        for i, r in enumerate(self.scn.resources):
            u[v.pend[a][r]] = z3.And(sel.res != i, v.pend[a][r])
        u[v.lrej[a]] = True
        u[v.asked[a]] = self.asked_after(v, a, sel)
        return u

    def effect_release_on_reject(self, v: StateVars, a: int, sel: Selector) -> Writes:
        """executive.effect_release_on_reject: release what was acquired; FINISHED REJECTED."""
        me, none = self.small(a, self.w.agent), self.small(self.n, self.w.agent)
        u = Writes(v)
        for r in self.scn.resources:
            u[v.owner[r]] = z3.If(z3.And(v.acq[a][r], v.owner[r] == me), none, v.owner[r])
            u[v.acq[a][r]] = False
        u[v.lrej[a]] = False
        u[v.gmode[a]], u[v.gout[a]] = int(Mode.FINISHED), int(Outcome.REJECTED)
        return u

    def effect_reject_goal(self, v: StateVars, a: int, sel: Selector) -> Writes:
        if self.scn.options.bug_reject_to_formulated:
            u = self.clear_goal(v, a)
            u[v.phase[a]] = int(Phase.RETRYING)
            for t in self.scn.agent_slots[a]:
                u[v.cand[a][t]] = z3.Or(v.cand[a][t], v.gslot[a] == t)
            return u
        u = Writes(v)
        u[v.gmode[a]], u[v.gout[a]] = int(Mode.FINISHED), int(Outcome.REJECTED)
        return u

    def effect_dispatch_goal(self, v: StateVars, a: int, sel: Selector) -> Writes:
        u = Writes(v)
        u[v.gmode[a]], u[v.gdat[a]], u[v.waiting[a]] = int(Mode.DISPATCHED), v.now, v.now
        me, none = self.small(a, self.w.agent), self.small(self.n, self.w.agent)
        for r in self.scn.resources:
            if is_promise_token(r):
                drop = z3.And(v.acq[a][r], v.acq[a].get(r[len("PROMISE-"):], z3.BoolVal(False)))
                u[v.req[a][r]] = z3.And(v.req[a][r], z3.Not(drop))
                u[v.acq[a][r]] = z3.And(v.acq[a][r], z3.Not(drop))
                u[v.owner[r]] = z3.If(z3.And(drop, v.owner[r] == me), none, v.owner[r])
            else:
                u[v.req[a][r]] = z3.Or(v.req[a][r], v.delayed[a][r])
        for t in self.scn.agent_slots[a]:
            u[v.cand[a][t]] = False
        if self.scn.options.latency > 0:   # executive.shares_late
            late = _or(v.gslot[a] == t for t in self.scn.agent_slots[a]
                       if shares_late(self.scn, t))
            u[v.asked[a]] = z3.If(late, v.now, self.none_time())
        return u

    def effect_share_promises(self, v: StateVars, a: int, sel: Selector) -> Writes:
        u = Writes(v)
        u[v.asked[a]] = self.w.none_time
        return u

    def effect_finish_action(self, v: StateVars, a: int, sel: Selector) -> Writes:
        """All effects at the end: deletes, then adds (adds win)."""
        u = Writes(v)
        u[v.running[a]], u[v.ends_at[a]] = False, self.w.none_time
        u[v.pos[a]], u[v.waiting[a]] = v.pos[a] + 1, v.now
        adds: dict[Atom, list[z3.BoolRef]] = {}
        dels: dict[Atom, list[z3.BoolRef]] = {}
        for s, vi, p, act in self.plan_cases(a):
            here = self.at_action(v, a, s, vi, p)
            for x in act.adds:
                adds.setdefault(x, []).append(here)
            for x in act.deletes:
                dels.setdefault(x, []).append(here)
        for x in set(adds) | set(dels):
            var = v.fact.get(x, v.local[a].get(x))
            if var is not None:   # an atom neither shared nor this agent's own: no variable
                u[var] = z3.Or(z3.And(var, z3.Not(_or(dels.get(x, [])))), _or(adds.get(x, [])))
        return u

    def withdraw(self, v: StateVars, a: int, failed: bool) -> Writes:
        """executive._withdraw_promises: do-not-invalidate promises (and with the planted bug,
        all promises of a failed goal) become orphans; the rest vanish with the goal."""
        o = self.scn.options
        keep_all = failed and o.bug_keep_promises_on_failure
        u = Writes(v)
        for (s, k), (p, valid, fat) in v.orphan[a].items():
            t = self.scn.slots[s].promises[k]
            if not (keep_all or self.survives_goal(t.dni)):
                continue
            nv = self.anchor(v, a) + self.time(t.offset)
            kept = z3.And(z3.BoolVal(o.use_promises), self.promising(v, a), v.gslot[a] == s,
                          z3.UGE(nv, v.now))
            u[p] = z3.Or(kept, p)
            u[valid] = z3.If(kept, nv, valid)
            u[fat] = z3.If(kept, v.gfat[a], fat)
        return u

    def _fail(self, v: StateVars, a: int) -> Writes:
        u = self.withdraw(v, a, failed=True)
        u[v.gmode[a]], u[v.gout[a]] = int(Mode.FINISHED), int(Outcome.FAILED)
        u[v.running[a]], u[v.ends_at[a]] = False, self.w.none_time
        u[v.asked[a]] = self.w.none_time
        return u

    def effect_fail_action(self, v: StateVars, a: int, sel: Selector) -> Writes:
        return self._fail(v, a)

    def effect_timeout_action(self, v: StateVars, a: int, sel: Selector) -> Writes:
        return self._fail(v, a)

    def effect_complete_goal(self, v: StateVars, a: int, sel: Selector) -> Writes:
        u = self.withdraw(v, a, failed=False)
        u[v.gmode[a]], u[v.gout[a]] = int(Mode.FINISHED), int(Outcome.COMPLETED)
        u[v.asked[a]] = self.w.none_time
        return u

    def effect_retract_goal(self, v: StateVars, a: int, sel: Selector) -> Writes:
        me, none = self.small(a, self.w.agent), self.small(self.n, self.w.agent)
        keep = (v.gout[a] == int(Outcome.FAILED) if self.scn.options.bug_keep_locks_on_failure
                else z3.BoolVal(False))
        u = self.clear_goal(v, a)
        for r in self.scn.resources:
            u[v.owner[r]] = z3.If(z3.And(z3.Not(keep), v.acq[a][r], v.owner[r] == me), none, v.owner[r])
        retry = z3.And(v.gout[a] != int(Outcome.COMPLETED), _or(v.cand[a].values()))
        u[v.phase[a]] = z3.If(retry, self.small(int(Phase.RETRYING), v.phase[a]),
                              self.small(int(Phase.CYCLE_WAIT), v.phase[a]))
        for t in self.scn.agent_slots[a]:
            u[v.cand[a][t]] = z3.And(retry, v.cand[a][t])
        return u

    def effect_reformulate_maintain(self, v: StateVars, a: int, sel: Selector) -> Writes:
        u = Writes(v)
        u[v.phase[a]], u[v.cycle_start[a]] = int(Phase.FORMULATING), v.now
        u[v.burst_at[a]] = self.w.none_time
        return u

    def effect_acquire_delayed(self, v: StateVars, a: int, sel: Selector) -> Writes:
        me, none = self.small(a, self.w.agent), self.small(self.n, self.w.agent)
        u = Writes(v)
        for i, r in enumerate(self.scn.resources):
            if is_promise_token(r):
                continue
            tok = promise_token(r)
            this = sel.res == i
            u[v.owner[r]] = z3.If(this, me, v.owner[r])
            u[v.acq[a][r]] = z3.Or(this, v.acq[a][r])
            if tok in v.owner:
                u[v.owner[tok]] = z3.If(z3.And(this, v.owner[tok] == me), none, v.owner[tok])
                u[v.acq[a][tok]] = z3.And(z3.Not(this), v.acq[a][tok])
                u[v.req[a][tok]] = z3.And(z3.Not(this), v.req[a][tok])
        return u

    def effect_start_action(self, v: StateVars, a: int, sel: Selector) -> Writes:
        """RUNNING; it ends in second now + d + 1 (the integer-second loop, docs/steps.md)."""
        u = Writes(v)
        u[v.running[a]], u[v.ends_at[a]] = True, v.now + sel.dur + 1
        return u

    def effect_stall_agent(self, v: StateVars, a: int, sel: Selector) -> Writes:
        u = Writes(v)
        u[v.phase[a]] = int(Phase.STALLED)
        return u

    def effect_advance_time(self, v: StateVars, sel: Selector) -> Writes:
        _, t = self.next_event(v)
        u = Writes(v)
        u[v.now] = t
        for a in range(self.n):
            kept = (v.phase[a] == int(Phase.STALLED) if self.scn.options.promise_expiry == "by-promiser"
                    else z3.BoolVal(False))
            for p, valid, fat in v.orphan[a].values():
                gone = z3.And(p, z3.ULT(valid, t), z3.Not(kept))
                u[p] = z3.And(p, z3.Not(gone))
                u[valid] = z3.If(gone, self.time(0), valid)
                u[fat] = z3.If(gone, self.time(0), fat)
        return u

    # ============================================================================ relation
    def step_cases(self, v: StateVars, sel: Selector) -> list[StepCase]:
        """One case per (row of the step table, agent) the selector can pick."""
        out = []
        total = sum(len(list(self._agents(k))) for k in STEPS)
        for kind in STEPS:
            effect = getattr(self, f"effect_{kind.name}")
            for a in self._agents(kind):
                if self.on_build is not None:
                    who = "" if a is None else f" of {self.scn.agents[a]}"
                    self.on_build(f"{kind.name}{who}", len(out), total)
                writes = effect(v, sel) if a is None else effect(v, a, sel)
                out.append(StepCase(kind, a, self.guard_for(v, kind, a, sel), writes))
        return out

    def picked(self, sel: Selector, kind: StepKind | str, a: int | None) -> z3.BoolRef:
        """The selector picks this row (and, for an agent's row, this agent)."""
        name = kind if isinstance(kind, str) else kind.name
        k = z3.BitVecVal(STEP_NAMES.index(name), self.w.kind)
        return sel.kind == k if a is None else z3.And(sel.kind == k, sel.who == a)

    def transition(self, i: int) -> z3.BoolRef:
        """T(i): state i → state i+1 by exactly one enabled labelled step.  Each variable takes
        the value of the picked step's effect if it is in that step's write set, and keeps its
        value otherwise (the frame)."""
        return self.instance(("T",), self._transition, i)

    # ---------------------------------------------------------------------------- shifting
    def instance(self, key: tuple, build: Callable[[int], z3.ExprRef], i: int) -> z3.ExprRef:
        """`build(i)` for any i, built once in Python at i = 0 and renamed by z3 for the rest.

        `build(j)` may mention only the variables of states j and j+1 and selector j; the
        Python construction of a Xenonite transition takes seconds, the renaming milliseconds."""
        v = self.sv(i)
        if key not in v.cache:
            template = self.sv(0).cache.get(key)
            if template is None:
                template = self.sv(0).cache[key] = build(0)
            v.cache[key] = template if i == 0 else z3.substitute(template, *self._shift_pairs(i))
        return v.cache[key]

    def _shift_pairs(self, i: int) -> list[tuple[z3.ExprRef, z3.ExprRef]]:
        """(variable of states 0/1 and selector 0, the same variable of states i/i+1, selector i)."""
        pairs = []
        for src, dst in ((self.sv(0), self.sv(i)), (self.sv(1), self.sv(i + 1))):
            a, b = src.all_vars(), dst.all_vars()
            pairs += [(a[n], b[n]) for n in a]
        pairs += list(zip(self.sel(0).fields(), self.sel(i).fields()))
        return pairs

    def lane_transition(self, i: int, lane: int | None) -> z3.BoolRef:
        """T restricted to one lane (proofs/chain.py): the steps of agent `lane`, or, for
        None, the system's steps (end_scenario, advance_time).  The same relation as
        `transition` with the other rows' cases left out, so it is smaller to build and to
        solve; together the lanes are every row of the step table."""
        return self.instance(("T", "lane", lane), lambda j: self._transition(j, lane), i)

    def _transition(self, i: int, lane: int | None | str = "all") -> z3.BoolRef:
        v, w, sel = self.sv(i), self.sv(i + 1), self.sel(i)
        if ("cases",) not in v.cache:
            v.cache[("cases",)] = self.step_cases(v, sel)
        cases = v.cache[("cases",)]
        if lane != "all":
            cases = [c for c in cases if c.agent == lane]
        conj = [_or(z3.And(self.picked(sel, c.kind, c.agent), c.guard) for c in cases)]
        conj.append(self.canonical_selector(sel))
        cur, nxt = v.all_vars(), w.all_vars()
        conj += [nxt[name] == self.next_value(name, cur[name], cases, sel) for name in nxt
                 if not name.startswith(MONITOR_PREFIX)]
        for a in range(self.n if self.monitors else 0):
            for key, var in w.ach[a].items():
                name = w.name_of(var)
                conj.append(var == z3.Or(self.next_value(name, cur[name], cases, sel),
                                         self.monitor(v, w, a, key)))
        return z3.And(conj)

    def next_value(self, name: str, var: z3.ExprRef, cases: list[StepCase], sel: Selector
                   ) -> z3.ExprRef:
        """The value of `name` after the picked step: its write, or `var` (the frame)."""
        writers = [(self.picked(sel, c.kind, c.agent), c.writes.values[name])
                   for c in cases if name in c.writes.values]
        return _select(writers, var)

    def canonical_selector(self, sel: Selector) -> z3.BoolRef:
        """Arguments a step does not use are 0, so each labelled step is one selector value."""
        conj = []
        for field, arg in (("slot", "goal"), ("dur", "duration"), ("res", "resource")):
            users = [k for k in STEPS if k.arg == arg]
            conj.append(z3.Implies(z3.Not(_or(self.picked(sel, k, None) for k in users)),
                                   getattr(sel, field) == 0))
        globals_ = [k for k in STEPS if k.scope == "global"]
        conj.append(z3.Implies(_or(self.picked(sel, k, None) for k in globals_), sel.who == 0))
        return z3.And(conj)

    def decode_step(self, model: z3.ModelRef, i: int) -> Step:
        """The executive-level step picked by transition i in a model."""
        sel = self.sel(i)
        ev = lambda x: model.eval(x, model_completion=True).as_long()  # noqa: E731
        kind = STEPS[ev(sel.kind)]
        a = None if kind.scope == "global" else ev(sel.who)
        if kind.arg is None:
            return Step(kind.name, a)
        if kind.arg == "to":
            return Step(kind.name, a, (("to", ev(self.sv(i + 1).now)),))
        x = ev(getattr(sel, ARG_FIELD[kind.arg]))
        value = self.scn.resources[x] if kind.arg == "resource" else x
        return Step(kind.name, a, ((kind.arg, value),))

    def step_equals(self, i: int, step: Step) -> z3.BoolRef:
        """The selector of transition i picks exactly this executive step."""
        sel = self.sel(i)
        kind = BY_NAME[step.name]
        conj = [self.picked(sel, kind, step.agent)]
        if kind.arg in ARG_FIELD:
            x = step.arg(kind.arg)
            value = self.scn.resources.index(str(x)) if kind.arg == "resource" else int(x)
            conj.append(getattr(sel, ARG_FIELD[kind.arg]) == value)
        return z3.And(conj)

    def writes_of(self, kind: str) -> set[str]:
        """The variables a step kind may change (its write set), over all agents."""
        v, sel = self.sv(0), self.sel(0)
        return {name for c in self.step_cases(v, sel) if c.kind.name == kind
                for name in c.writes.names()}


__all__ = ["Encoding", "Selector", "StepCase", "ZActivePromise", "Unsupported", "z3_holds",
           "ARG_FIELD"]
