"""The timed transition system in z3: initial state, one function per executive step (guard,
then effect; the frame is every variable the effect does not name), and the transition
relation built from them with one step-selector per transition.

Each `guard_<step>` / `effect_<step>` pair mirrors `can_<step>` / `effect_<step>` in
model/executive.py.  Deadlock and time advance are built from the same guards.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Callable, Iterable, Mapping

import z3

from promisecheck.encodings.formula_z3 import ZPromise, z3_formulable, z3_promised_times
from promisecheck.encodings.formula_z3 import z3_all as _and, z3_any as _or
from promisecheck.encodings.layout import (
    NO_PLAN, NONE_TIME, TIME_BITS, Layout, StateVars, Unsupported, atom_name, encode_state,
)
from promisecheck.model.executive import PROGRESS_STEPS, initial_state
from promisecheck.model.formula import Atom, GAnd, GAtom, GEq, GExists, GForall, GNode, GNot, GOr
from promisecheck.model.scenario import ActionInstance, Scenario, is_promise_token, promise_token
from promisecheck.model.state import Mode, Outcome, Phase, Step

STEP_KINDS: tuple[str, ...] = PROGRESS_STEPS + ("advance_time", "stall_agent")
Updates = dict[str, z3.ExprRef]


def _bv(v: int, w: int = TIME_BITS) -> z3.BitVecRef:
    return z3.BitVecVal(v, w)


def _select(cases: list[tuple[z3.BoolRef, z3.ExprRef]], default: z3.ExprRef) -> z3.ExprRef:
    out = default
    for cond, val in reversed(cases):
        out = z3.If(cond, val, out)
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
    """The choice made by transition i: step kind, agent, and its argument (slot, duration,
    resource index)."""
    kind: z3.BitVecRef
    who: z3.BitVecRef
    slot: z3.BitVecRef
    dur: z3.BitVecRef
    res: z3.BitVecRef


class Encoding:
    """A scenario compiled to z3.  `sv(i)` are the variables of state i, `sel(i)` the selector
    of transition i (from state i to i+1)."""

    def __init__(self, scn: Scenario) -> None:
        self.scn = scn
        self.lay = Layout(scn)
        self.lay.check_supported()
        self.n = len(scn.agents)
        self._sv: dict[int, StateVars] = {}
        self._sel: dict[int, Selector] = {}

    # ---------------------------------------------------------------------------- variables
    def sv(self, i: int) -> StateVars:
        if i not in self._sv:
            self._sv[i] = StateVars(self.lay, i)
        return self._sv[i]

    def sel(self, i: int) -> Selector:
        if i not in self._sel:
            S = self.lay.slot_bits
            rb = max(1, len(self.lay.base_resources).bit_length())
            self._sel[i] = Selector(z3.BitVec(f"kind@{i}", 5), z3.BitVec(f"who@{i}", self.lay.agent_bits),
                                    z3.BitVec(f"arg_slot@{i}", S), z3.BitVec(f"arg_dur@{i}", TIME_BITS),
                                    z3.BitVec(f"arg_res@{i}", rb))
        return self._sel[i]

    def init(self, v: StateVars) -> z3.BoolRef:
        """The initial-state predicate: exactly the executive's initial state."""
        from promisecheck.encodings.layout import state_equals
        return state_equals(v, encode_state(self.lay, initial_state(self.scn)))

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
        if self.scn.options.semantics == "cx":
            return v.gfat[b]
        return z3.If(v.gdat[b] == NONE_TIME, v.gfat[b], v.gdat[b])

    # ---------------------------------------------------------------------------- promises
    def current_promises(self, v: StateVars, b: int) -> list[tuple[tuple, z3.BoolRef, bool, z3.BitVecRef, Atom | None, int, int]]:
        """b's goal's promises, one entry per (atom, sign, j-th template on it in the slot)."""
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
        base = _and([self.promising(v, b)]) if scn.options.use_promises else z3.BoolVal(False)
        for (atom, neg, j), members in sorted(groups.items(), key=lambda kv: min(kv[1])):
            here = _or(self.at_slot(v, b, s) for s, _ in members)
            valid = self.anchor(v, b) + _select(
                [(self.at_slot(v, b, s), _bv(scn.slots[s].promises[k].offset)) for s, k in members],
                _bv(0))
            present = z3.And(base, here, z3.UGE(valid, v.now))
            out.append((("cur", b, atom, neg, j), present, neg, valid, atom, min(members)[0], j))
        v.cache[key] = out
        return out

    def orphan_promises(self, v: StateVars, b: int) -> list[tuple[tuple, z3.BoolRef, bool, z3.BitVecRef, Atom]]:
        out = []
        for (s, k), (p, valid, _) in v.orphan[b].items():
            t = self.scn.slots[s].promises[k]
            out.append((("orph", b, s, k), z3.And(p, z3.UGE(valid, v.now)), t.negated, valid, t.atom))
        return out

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
                cur = sorted(self.current_promises(v, b), key=lambda e: (e[5], e[6]))
                for k, present, neg, valid, atom, _, _ in cur:
                    table.setdefault(atom, []).append(ZPromise(k, present, neg, valid))
                for k, present, neg, valid, atom in self.orphan_promises(v, b):
                    table.setdefault(atom, []).append(ZPromise(k, present, neg, valid))
        fn = lambda x: table.get(x, [])  # noqa: E731
        v.cache[key] = fn
        return fn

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
        cases = [(z3.And(v.gslot[a] == s, v.variant[a] == vi), _bv(len(plan.actions), 4))
                 for s in self.scn.agent_slots[a] for vi, plan in enumerate(self.scn.slots[s].plans)]
        return _select(cases, _bv(0, 4))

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

    # ============================================================================ guards
    def guard_formulate_goals(self, v: StateVars, a: int, s: int) -> z3.BoolRef:
        return z3.And(self.live(v, a), v.phase[a] == int(Phase.FORMULATING), self.passes(v, a, s))

    def guard_request_locks(self, v: StateVars, a: int) -> z3.BoolRef:
        rs = self.scn.resources
        return z3.And(self.goal_in(v, a, Mode.COMMITTED),
                      z3.Not(_or(v.acq[a][r] for r in rs)), _or(v.req[a][r] for r in rs),
                      _and(z3.Implies(v.req[a][r], v.owner[r] == self.n) for r in rs))

    def guard_reject_goal(self, v: StateVars, a: int) -> z3.BoolRef:
        rs = self.scn.resources
        return z3.And(self.goal_in(v, a, Mode.COMMITTED), z3.Not(_or(v.acq[a][r] for r in rs)),
                      _or(z3.And(v.req[a][r], v.owner[r] != self.n) for r in rs))

    def guard_dispatch_goal(self, v: StateVars, a: int) -> z3.BoolRef:
        return z3.And(self.goal_in(v, a, Mode.COMMITTED),
                      _and(z3.Implies(v.req[a][r], v.acq[a][r]) for r in self.scn.resources))

    def guard_acquire_delayed(self, v: StateVars, a: int, r: str) -> z3.BoolRef:
        free = z3.BoolVal(True) if self.scn.options.bug_take_delayed_resource else v.owner[r] == self.n
        return z3.And(self.goal_in(v, a, Mode.DISPATCHED), v.delayed[a][r], z3.Not(v.acq[a][r]), free)

    def guard_start_action(self, v: StateVars, a: int, d: z3.BitVecRef) -> z3.BoolRef:
        lo = self.current(v, a, lambda act: _bv(act.duration[0]), _bv(0), "lo")
        hi = self.current(v, a, lambda act: _bv(act.duration[1]), _bv(0), "hi")
        return z3.And(self.waiting_action(v, a), z3.ULE(lo, d), z3.ULE(d, hi), self.cond_holds(v, a))

    def ended_action(self, v: StateVars, a: int) -> z3.BoolRef:
        return z3.And(self.goal_in(v, a, Mode.DISPATCHED), v.running[a], z3.UGE(v.now, v.ends_at[a]),
                      z3.ULT(v.pos[a], self.plan_len(v, a)))

    def guard_finish_action(self, v: StateVars, a: int) -> z3.BoolRef:
        return self.ended_action(v, a)

    def guard_fail_action(self, v: StateVars, a: int) -> z3.BoolRef:
        return z3.And(self.ended_action(v, a),
                      self.current(v, a, lambda act: z3.BoolVal(act.may_fail), z3.BoolVal(False), "may_fail"))

    def timeout_of(self, v: StateVars, a: int) -> tuple[z3.BoolRef, z3.BitVecRef]:
        has = self.current(v, a, lambda act: z3.BoolVal(act.pending_timeout is not None), z3.BoolVal(False),
                           "has_timeout")
        t = self.current(v, a, lambda act: _bv(act.pending_timeout or 0), _bv(0), "timeout")
        return has, t

    def guard_timeout_action(self, v: StateVars, a: int) -> z3.BoolRef:
        has, t = self.timeout_of(v, a)
        return z3.And(self.waiting_action(v, a), has, z3.UGE(v.now, v.waiting[a] + t),
                      z3.Not(self.cond_holds(v, a)))

    def guard_complete_goal(self, v: StateVars, a: int) -> z3.BoolRef:
        return z3.And(self.goal_in(v, a, Mode.DISPATCHED), z3.Not(v.running[a]),
                      z3.UGE(v.pos[a], self.plan_len(v, a)))

    def guard_retract_goal(self, v: StateVars, a: int) -> z3.BoolRef:
        return self.goal_in(v, a, Mode.FINISHED)

    def guard_retry_next_child(self, v: StateVars, a: int, s: int) -> z3.BoolRef:
        return z3.And(self.live(v, a), v.phase[a] == int(Phase.RETRYING), v.cand[a][s])

    def guard_reformulate_maintain(self, v: StateVars, a: int) -> z3.BoolRef:
        return z3.And(self.live(v, a), v.phase[a] == int(Phase.CYCLE_WAIT),
                      z3.UGT(v.now, v.cycle_start[a] + self.scn.options.reformulate_after))

    def guard_end_scenario(self, v: StateVars) -> z3.BoolRef:
        return z3.And(z3.Not(v.ended), z3_holds(self.scn.end_condition, self.atom_value(v, None)))

    def guard_stall_agent(self, v: StateVars, a: int) -> z3.BoolRef:
        return z3.And(self.goal_in(v, a, Mode.DISPATCHED), z3.BoolVal(self.scn.spec.agents[a].may_stall))

    def any_enabled(self, v: StateVars, kind: str, a: int | None) -> z3.BoolRef:
        """Some choice of `kind` (by agent `a`) is enabled: built from the step's own guard."""
        if kind == "end_scenario":
            return self.guard_end_scenario(v)
        if kind == "formulate_goals":
            return _or(self.guard_formulate_goals(v, a, s) for s in self.scn.agent_slots[a])
        if kind == "retry_next_child":
            return _or(self.guard_retry_next_child(v, a, s) for s in self.scn.agent_slots[a])
        if kind == "acquire_delayed":
            return _or(self.guard_acquire_delayed(v, a, r) for r in self.lay.base_resources)
        if kind == "start_action":
            lo = self.current(v, a, lambda act: _bv(act.duration[0]), _bv(0), "lo")
            return self.guard_start_action(v, a, lo)
        if kind == "advance_time":
            return self.guard_advance_time(v)
        return getattr(self, f"guard_{kind}")(v, a)

    def urgent(self, v: StateVars) -> z3.BoolRef:
        """Some urgent (progress) step is enabled."""
        key = ("urgent",)
        if key not in v.cache:
            terms = [self.guard_end_scenario(v)]
            for a in range(self.n):
                terms += [self.any_enabled(v, k, a) for k in PROGRESS_STEPS if k != "end_scenario"]
            v.cache[key] = _or(terms)
        return v.cache[key]

    # ---------------------------------------------------------------------------- time
    def event_times(self, v: StateVars) -> list[tuple[z3.BoolRef, z3.BitVecRef]]:
        """executive._event_times: (present, time) candidates."""
        o = self.scn.options
        shift = 1 if o.semantics == "cx" else 0
        formulating = _or(v.phase[a] == int(Phase.FORMULATING) for a in range(self.n))
        out: list[tuple[z3.BoolRef, z3.BitVecRef]] = []
        proms = []
        for b in range(self.n):
            proms += [(p, val) for _, p, _, val, _, _, _ in self.current_promises(v, b)]
            proms += [(p, val) for _, p, _, val, _ in self.orphan_promises(v, b)]
        for p, val in proms:
            out.append((p, val + 1))
            for lt in self.scn.lookaheads:
                out.append((z3.And(p, formulating, z3.UGT(val + shift, v.now + lt)), val + shift - lt))
        for a in range(self.n):
            notst = v.phase[a] != int(Phase.STALLED)
            out.append((z3.And(notst, v.phase[a] == int(Phase.CYCLE_WAIT)),
                        v.cycle_start[a] + (o.reformulate_after + 1)))
            disp = z3.And(notst, v.has_goal[a], v.gmode[a] == int(Mode.DISPATCHED))
            out.append((z3.And(disp, v.running[a]), v.ends_at[a]))
            has, t = self.timeout_of(v, a)
            out.append((z3.And(disp, z3.Not(v.running[a]), z3.ULT(v.pos[a], self.plan_len(v, a)), has),
                        v.waiting[a] + t))
        return out

    def next_event(self, v: StateVars) -> tuple[z3.BoolRef, z3.BitVecRef]:
        key = ("next",)
        if key not in v.cache:
            has, best = z3.BoolVal(False), _bv(0)
            for p, t in self.event_times(v):
                ok = z3.And(p, z3.UGT(t, v.now))
                best = z3.If(ok, z3.If(has, z3.If(z3.ULT(t, best), t, best), t), best)
                has = z3.Or(has, ok)
            v.cache[key] = (z3.simplify(has), best)
        return v.cache[key]

    def guard_advance_time(self, v: StateVars) -> z3.BoolRef:
        has, _ = self.next_event(v)
        return z3.And(z3.Not(v.ended), has, z3.Not(self.urgent(v)))

    def deadlocked(self, v: StateVars) -> z3.BoolRef:
        """Not final, and no step but stall_agent can fire: executive.is_deadlocked."""
        return z3.And(z3.Not(v.ended), z3.Not(self.urgent(v)), z3.Not(self.guard_advance_time(v)))

    # ============================================================================ effects
    def clear_goal(self, v: StateVars, a: int) -> Updates:
        """The goal's variables back to their canonical 'no goal' values."""
        u: Updates = {f"has_goal{a}": z3.BoolVal(False)}
        for name in ("gslot", "gmode", "gout", "gfat", "gdat", "gpfrom", "variant", "pos", "ends_at", "waiting"):
            w = getattr(v, name)[a].size()
            u[f"{name}{a}"] = _bv(0, w)
        u[f"gpb{a}"] = u[f"running{a}"] = z3.BoolVal(False)
        for c in range(self.n):
            u[f"from_cur{a}_{c}"] = z3.BoolVal(False)
            u[f"from_slot{a}_{c}"] = _bv(0, self.lay.slot_bits)
            u[f"from_fat{a}_{c}"] = _bv(0)
        for r in self.scn.resources:
            u[f"req{a}_{r}"] = u[f"acq{a}_{r}"] = z3.BoolVal(False)
        for r in self.lay.base_resources:
            u[f"delayed{a}_{r}"] = z3.BoolVal(False)
        return u

    def commit_values(self, v: StateVars, a: int, s: int, fat: z3.BitVecRef) -> Updates:
        """executive.commit for slot s: required, delayed, plan variant, from-goals."""
        scn, o = self.scn, self.scn.options
        slot = scn.slots[s]
        zp = self.slot_promised(v, a, s)
        fg = {b: _or(c for k, c in zp.from_goals.items() if k[0] == "cur" and k[1] == b)
              for b in range(self.n)}
        current = {b: z3.And(z3.Not(zp.sat), fg[b], self.promising(v, b)) for b in range(self.n)}
        u: Updates = {f"has_goal{a}": z3.BoolVal(True), f"gslot{a}": _bv(s, self.lay.slot_bits),
                      f"gfat{a}": fat, f"gdat{a}": _bv(NONE_TIME), f"gpb{a}": z3.Not(zp.sat),
                      f"gpfrom{a}": z3.If(z3.Or(zp.sat, z3.Not(zp.from_.has)), _bv(NONE_TIME), zp.from_.t),
                      f"pos{a}": _bv(0, 4), f"running{a}": z3.BoolVal(False),
                      f"ends_at{a}": _bv(NONE_TIME), f"waiting{a}": _bv(NONE_TIME)}
        for b in range(self.n):
            u[f"from_cur{a}_{b}"] = current[b]
            u[f"from_slot{a}_{b}"] = z3.If(current[b], v.gslot[b], _bv(0, self.lay.slot_bits))
            u[f"from_fat{a}_{b}"] = z3.If(current[b], v.gfat[b], _bv(0))
        delayed = {}
        for r in self.lay.base_resources:
            held = _or(z3.And(current[b], self.slot_needs(v, b, r)) for b in range(self.n))
            delayed[r] = (z3.And(z3.Not(zp.sat), held) if o.promise_resources and r in slot.resources
                          else z3.BoolVal(False))
            u[f"delayed{a}_{r}"] = delayed[r]
        for r in scn.resources:
            u[f"req{a}_{r}"] = self._required(r, slot.resources, delayed)
            u[f"acq{a}_{r}"] = z3.BoolVal(False)
        val = self.atom_value(v, a)
        ok, variant = z3.BoolVal(False), _bv(0, 4)
        for vi, plan in reversed(list(enumerate(slot.plans))):
            when = z3.BoolVal(True) if plan.when is None else z3_holds(plan.when, val)
            variant = z3.If(when, _bv(vi, 4), variant)
            ok = z3.Or(when, ok)
        u[f"variant{a}"] = z3.If(ok, variant, _bv(NO_PLAN, 4))
        u[f"gmode{a}"] = z3.If(ok, _bv(int(Mode.COMMITTED), 4), _bv(int(Mode.FINISHED), 4))
        u[f"gout{a}"] = z3.If(ok, _bv(int(Outcome.UNKNOWN), 2), _bv(int(Outcome.FAILED), 2))
        return u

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

    def _commit_for(self, v: StateVars, a: int, slot_sel: z3.BitVecRef, fat: z3.BitVecRef) -> Updates:
        """commit_values with the slot chosen by the selector (an ite over the agent's slots)."""
        per = {s: self.commit_values(v, a, s, fat) for s in self.scn.agent_slots[a]}
        if not per:
            return {}
        names = next(iter(per.values())).keys()
        out: Updates = {}
        slots = list(per)
        for name in names:
            cases = [(slot_sel == s, per[s][name]) for s in slots[:-1]]
            out[name] = _select(cases, per[slots[-1]][name])
        return out

    def effect_formulate_goals(self, v: StateVars, a: int, sel: Selector) -> Updates:
        u = self._commit_for(v, a, sel.slot, v.now)
        for t in self.scn.agent_slots[a]:
            u[f"cand{a}_{t}"] = z3.And(self.passes(v, a, t), sel.slot != t)
        u[f"phase{a}"] = _bv(int(Phase.ACTIVE), 3)
        u[f"burst_at{a}"] = v.now
        return u

    def effect_retry_next_child(self, v: StateVars, a: int, sel: Selector) -> Updates:
        fat = z3.If(v.burst_at[a] == NONE_TIME, v.now, v.burst_at[a])
        u = self._commit_for(v, a, sel.slot, fat)
        for t in self.scn.agent_slots[a]:
            u[f"cand{a}_{t}"] = z3.And(v.cand[a][t], sel.slot != t)
        u[f"phase{a}"] = _bv(int(Phase.ACTIVE), 3)
        return u

    def effect_request_locks(self, v: StateVars, a: int, sel: Selector) -> Updates:
        u: Updates = {}
        for r in self.scn.resources:
            u[f"owner_{r}"] = z3.If(v.req[a][r], _bv(a, self.lay.agent_bits), v.owner[r])
            u[f"acq{a}_{r}"] = v.req[a][r]
        return u

    def effect_reject_goal(self, v: StateVars, a: int, sel: Selector) -> Updates:
        if self.scn.options.bug_reject_to_formulated:
            u = self.clear_goal(v, a)
            u[f"phase{a}"] = _bv(int(Phase.RETRYING), 3)
            for t in self.scn.agent_slots[a]:
                u[f"cand{a}_{t}"] = z3.Or(v.cand[a][t], v.gslot[a] == t)
            return u
        return {f"gmode{a}": _bv(int(Mode.FINISHED), 4), f"gout{a}": _bv(int(Outcome.REJECTED), 2)}

    def effect_dispatch_goal(self, v: StateVars, a: int, sel: Selector) -> Updates:
        u: Updates = {f"gmode{a}": _bv(int(Mode.DISPATCHED), 4), f"gdat{a}": v.now, f"waiting{a}": v.now}
        me = _bv(a, self.lay.agent_bits)
        for r in self.scn.resources:
            if is_promise_token(r):
                drop = z3.And(v.acq[a][r], v.acq[a].get(r[len("PROMISE-"):], z3.BoolVal(False)))
                u[f"req{a}_{r}"] = z3.And(v.req[a][r], z3.Not(drop))
                u[f"acq{a}_{r}"] = z3.And(v.acq[a][r], z3.Not(drop))
                u[f"owner_{r}"] = z3.If(z3.And(drop, v.owner[r] == me), _bv(self.n, self.lay.agent_bits), v.owner[r])
            else:
                u[f"req{a}_{r}"] = z3.Or(v.req[a][r], v.delayed[a][r])
        for t in self.scn.agent_slots[a]:
            u[f"cand{a}_{t}"] = z3.BoolVal(False)
        return u

    def effect_acquire_delayed(self, v: StateVars, a: int, sel: Selector) -> Updates:
        me, none = _bv(a, self.lay.agent_bits), _bv(self.n, self.lay.agent_bits)
        rs = self.lay.base_resources
        u: Updates = {}
        for i, r in enumerate(rs):
            tok = promise_token(r)
            this = sel.res == i
            u[f"owner_{r}"] = z3.If(this, me, v.owner[r])
            u[f"acq{a}_{r}"] = z3.Or(this, v.acq[a][r])
            if tok in v.owner:
                u[f"owner_{tok}"] = z3.If(z3.And(this, v.owner[tok] == me), none, v.owner[tok])
                u[f"acq{a}_{tok}"] = z3.And(z3.Not(this), v.acq[a][tok])
                u[f"req{a}_{tok}"] = z3.And(z3.Not(this), v.req[a][tok])
        return u

    def effect_start_action(self, v: StateVars, a: int, sel: Selector) -> Updates:
        return {f"running{a}": z3.BoolVal(True), f"ends_at{a}": v.now + sel.dur + 1}

    def effect_finish_action(self, v: StateVars, a: int, sel: Selector) -> Updates:
        """All effects at the end: deletes, then adds (adds win)."""
        u: Updates = {f"running{a}": z3.BoolVal(False), f"ends_at{a}": _bv(NONE_TIME),
                      f"pos{a}": v.pos[a] + 1, f"waiting{a}": v.now}
        adds: dict[Atom, list[z3.BoolRef]] = {}
        dels: dict[Atom, list[z3.BoolRef]] = {}
        for s, vi, p, act in self.plan_cases(a):
            here = self.at_action(v, a, s, vi, p)
            for x in act.adds:
                adds.setdefault(x, []).append(here)
            for x in act.deletes:
                dels.setdefault(x, []).append(here)
        for x in set(adds) | set(dels):
            if x in v.fact:
                name, old = f"fact{atom_name(x)}", v.fact[x]
            elif x in v.local[a]:
                name, old = f"local{a}{atom_name(x)}", v.local[a][x]
            else:
                continue
            u[name] = z3.Or(z3.And(old, z3.Not(_or(dels.get(x, [])))), _or(adds.get(x, [])))
        return u

    def withdraw(self, v: StateVars, a: int, failed: bool) -> Updates:
        """executive._withdraw_promises: do-not-invalidate promises (and with the planted bug,
        all promises of a failed goal) become orphans; the rest vanish with the goal."""
        o = self.scn.options
        keep_all = failed and o.bug_keep_promises_on_failure
        u: Updates = {}
        for (s, k), (p, valid, fat) in v.orphan[a].items():
            t = self.scn.slots[s].promises[k]
            if not (keep_all or (t.dni and o.semantics == "cx")):
                continue
            nv = self.anchor(v, a) + t.offset
            kept = z3.And(z3.BoolVal(o.use_promises), self.promising(v, a), v.gslot[a] == s, z3.UGE(nv, v.now))
            u[f"orph{a}_{s}_{k}"] = z3.Or(kept, p)
            u[f"orph_valid{a}_{s}_{k}"] = z3.If(kept, nv, valid)
            u[f"orph_fat{a}_{s}_{k}"] = z3.If(kept, v.gfat[a], fat)
        return u

    def _fail(self, v: StateVars, a: int) -> Updates:
        u = self.withdraw(v, a, failed=True)
        u.update({f"gmode{a}": _bv(int(Mode.FINISHED), 4), f"gout{a}": _bv(int(Outcome.FAILED), 2),
                  f"running{a}": z3.BoolVal(False), f"ends_at{a}": _bv(NONE_TIME)})
        return u

    def effect_fail_action(self, v: StateVars, a: int, sel: Selector) -> Updates:
        return self._fail(v, a)

    def effect_timeout_action(self, v: StateVars, a: int, sel: Selector) -> Updates:
        return self._fail(v, a)

    def effect_complete_goal(self, v: StateVars, a: int, sel: Selector) -> Updates:
        u = self.withdraw(v, a, failed=False)
        u.update({f"gmode{a}": _bv(int(Mode.FINISHED), 4), f"gout{a}": _bv(int(Outcome.COMPLETED), 2)})
        return u

    def effect_retract_goal(self, v: StateVars, a: int, sel: Selector) -> Updates:
        me, none = _bv(a, self.lay.agent_bits), _bv(self.n, self.lay.agent_bits)
        keep = (v.gout[a] == int(Outcome.FAILED)) if self.scn.options.bug_keep_locks_on_failure else z3.BoolVal(False)
        u = self.clear_goal(v, a)
        for r in self.scn.resources:
            u[f"owner_{r}"] = z3.If(z3.And(z3.Not(keep), v.acq[a][r], v.owner[r] == me), none, v.owner[r])
        retry = z3.And(v.gout[a] != int(Outcome.COMPLETED), _or(v.cand[a].values()))
        u[f"phase{a}"] = z3.If(retry, _bv(int(Phase.RETRYING), 3), _bv(int(Phase.CYCLE_WAIT), 3))
        for t in self.scn.agent_slots[a]:
            u[f"cand{a}_{t}"] = z3.And(retry, v.cand[a][t])
        return u

    def effect_reformulate_maintain(self, v: StateVars, a: int, sel: Selector) -> Updates:
        return {f"phase{a}": _bv(int(Phase.FORMULATING), 3), f"cycle_start{a}": v.now,
                f"burst_at{a}": _bv(NONE_TIME)}

    def effect_stall_agent(self, v: StateVars, a: int, sel: Selector) -> Updates:
        return {f"phase{a}": _bv(int(Phase.STALLED), 3)}

    def effect_end_scenario(self, v: StateVars, sel: Selector) -> Updates:
        u: Updates = {"ended": z3.BoolVal(True)}
        for a in range(self.n):
            u.update(self.clear_goal(v, a))
            for t in self.scn.agent_slots[a]:
                u[f"cand{a}_{t}"] = z3.BoolVal(False)
            for (s, k) in v.orphan[a]:
                u[f"orph{a}_{s}_{k}"] = z3.BoolVal(False)
                u[f"orph_valid{a}_{s}_{k}"] = _bv(0)
                u[f"orph_fat{a}_{s}_{k}"] = _bv(0)
        for r in self.scn.resources:
            u[f"owner_{r}"] = _bv(self.n, self.lay.agent_bits)
        return u

    def effect_advance_time(self, v: StateVars, sel: Selector) -> Updates:
        _, t = self.next_event(v)
        u: Updates = {"now": t}
        for a in range(self.n):
            for (s, k), (p, valid, fat) in v.orphan[a].items():
                gone = z3.And(p, z3.ULT(valid, t))
                u[f"orph{a}_{s}_{k}"] = z3.And(p, z3.Not(gone))
                u[f"orph_valid{a}_{s}_{k}"] = z3.If(gone, _bv(0), valid)
                u[f"orph_fat{a}_{s}_{k}"] = z3.If(gone, _bv(0), fat)
        return u

    # ============================================================================ relation
    def step_cases(self, v: StateVars, sel: Selector) -> list[tuple[str, int | None, z3.BoolRef, Updates]]:
        """(kind, agent, guard, updates) for every (kind, agent) the selector can pick."""
        out = []
        out.append(("end_scenario", None, self.guard_end_scenario(v), self.effect_end_scenario(v, sel)))
        out.append(("advance_time", None, self.guard_advance_time(v), self.effect_advance_time(v, sel)))
        for a in range(self.n):
            for kind in STEP_KINDS:
                if kind in ("end_scenario", "advance_time"):
                    continue
                out.append((kind, a, self.guard_for(v, kind, a, sel), getattr(self, f"effect_{kind}")(v, a, sel)))
        return out

    def guard_for(self, v: StateVars, kind: str, a: int, sel: Selector) -> z3.BoolRef:
        if kind == "formulate_goals":
            return _or(z3.And(sel.slot == s, self.guard_formulate_goals(v, a, s)) for s in self.scn.agent_slots[a])
        if kind == "retry_next_child":
            return _or(z3.And(sel.slot == s, self.guard_retry_next_child(v, a, s)) for s in self.scn.agent_slots[a])
        if kind == "acquire_delayed":
            return _or(z3.And(sel.res == i, self.guard_acquire_delayed(v, a, r))
                       for i, r in enumerate(self.lay.base_resources))
        if kind == "start_action":
            return self.guard_start_action(v, a, sel.dur)
        return getattr(self, f"guard_{kind}")(v, a)

    def picked(self, sel: Selector, kind: str, a: int | None) -> z3.BoolRef:
        k = z3.BitVecVal(STEP_KINDS.index(kind), 5)
        return sel.kind == k if a is None else z3.And(sel.kind == k, sel.who == a)

    def transition(self, i: int) -> z3.BoolRef:
        """T(i): state i → state i+1 by exactly one enabled labelled step.  Each variable takes
        the value of the picked step's effect if it names it, and keeps its value otherwise."""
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
        s0, si = self.sel(0), self.sel(i)
        pairs += [(getattr(s0, f), getattr(si, f)) for f in ("kind", "who", "slot", "dur", "res")]
        return pairs

    def _transition(self, i: int) -> z3.BoolRef:
        v, w, sel = self.sv(i), self.sv(i + 1), self.sel(i)
        cases = self.step_cases(v, sel)
        conj = [_or(z3.And(self.picked(sel, k, a), g) for k, a, g, _ in cases)]
        conj.append(self.canonical_selector(sel))
        writes: dict[str, list[tuple[z3.BoolRef, z3.ExprRef]]] = {}
        for k, a, _, upd in cases:
            p = self.picked(sel, k, a)
            for name, e in upd.items():
                writes.setdefault(name, []).append((p, e))
        cur, nxt = v.all_vars(), w.all_vars()
        for name, var in nxt.items():
            conj.append(var == _select(writes.get(name, []), cur[name]))
        return z3.And(conj)

    def canonical_selector(self, sel: Selector) -> z3.BoolRef:
        """Arguments a step does not use are 0, so each labelled step is one selector value."""
        uses_slot = _or(sel.kind == STEP_KINDS.index(k) for k in ("formulate_goals", "retry_next_child"))
        uses_dur = sel.kind == STEP_KINDS.index("start_action")
        uses_res = sel.kind == STEP_KINDS.index("acquire_delayed")
        is_global = _or(sel.kind == STEP_KINDS.index(k) for k in ("end_scenario", "advance_time"))
        return z3.And(z3.Implies(z3.Not(uses_slot), sel.slot == 0), z3.Implies(z3.Not(uses_dur), sel.dur == 0),
                      z3.Implies(z3.Not(uses_res), sel.res == 0), z3.Implies(is_global, sel.who == 0))

    def decode_step(self, model: z3.ModelRef, i: int) -> Step:
        """The executive-level step picked by transition i in a model."""
        sel = self.sel(i)
        ev = lambda x: model.eval(x, model_completion=True).as_long()  # noqa: E731
        kind = STEP_KINDS[ev(sel.kind)]
        if kind == "end_scenario":
            return Step(kind)
        if kind == "advance_time":
            return Step(kind, None, (("to", ev(self.sv(i + 1).now)),))
        a = ev(sel.who)
        if kind in ("formulate_goals", "retry_next_child"):
            return Step(kind, a, (("goal", ev(sel.slot)),))
        if kind == "start_action":
            return Step(kind, a, (("duration", ev(sel.dur)),))
        if kind == "acquire_delayed":
            return Step(kind, a, (("resource", self.lay.base_resources[ev(sel.res)]),))
        return Step(kind, a)

    def step_equals(self, i: int, step: Step) -> z3.BoolRef:
        """The selector of transition i picks exactly this executive step."""
        sel = self.sel(i)
        ch = dict(step.choice)
        conj = [self.picked(sel, step.name, step.agent)]
        if step.name in ("formulate_goals", "retry_next_child"):
            conj.append(sel.slot == int(ch["goal"]))
        if step.name == "start_action":
            conj.append(sel.dur == int(ch["duration"]))
        if step.name == "acquire_delayed":
            conj.append(sel.res == self.lay.base_resources.index(str(ch["resource"])))
        return z3.And(conj)


def writes_of(enc: Encoding, kind: str) -> set[str]:
    """The variables a step kind may change (its declared support), for the support check."""
    v, sel = enc.sv(0), enc.sel(0)
    names: set[str] = set()
    for k, a, _, upd in enc.step_cases(v, sel):
        if k == kind:
            names |= set(upd)
    return names


__all__ = ["Encoding", "STEP_KINDS", "Unsupported", "z3_holds", "writes_of"]
