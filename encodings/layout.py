"""The state variables of the encoding and the one-to-one map between executive states and
their values.  Bit-vectors for times, goal slots, modes and lock owners; Booleans for facts.

Where the executive has "no value" (-1, no goal, no promise) the encoding holds a canonical
value (all ones for times, zero/false otherwise), so `encode_state` is injective and
`decode_state(encode_state(s)) == s`.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Mapping

import z3

from promisecheck.model.errors import PromisecheckError
from promisecheck.model.formula import Atom, GNode, atoms
from promisecheck.model.scenario import Scenario, is_promise_token
from promisecheck.model.state import AgentState, Goal, GoalRef, Mode, Outcome, Phase, Promise, State

TIME_BITS = 16
NONE_TIME = (1 << TIME_BITS) - 1
NO_PLAN = 15          # plan variant of a goal whose expansion failed (executive: -1)


class Unsupported(PromisecheckError):
    """The scenario uses a feature the encoding does not cover (it says which)."""


def _bits(n: int) -> int:
    return max(1, (n).bit_length())


@dataclass(frozen=True)
class Layout:
    """Which variables exist for a scenario, and their widths."""
    scn: Scenario

    @cached_property
    def slot_bits(self) -> int:
        return _bits(len(self.scn.slots))

    @cached_property
    def agent_bits(self) -> int:
        return _bits(len(self.scn.agents))

    @cached_property
    def shared_atoms(self) -> tuple[Atom, ...]:
        return tuple(sorted(a for a in self._universe() if a[0] in self.scn.shared_preds))

    @cached_property
    def local_atoms(self) -> tuple[tuple[Atom, ...], ...]:
        out = []
        for a in range(len(self.scn.agents)):
            mine = set(self.scn.init_local[a])
            for i in self.scn.agent_slots[a]:
                mine |= self._slot_atoms(i)
            out.append(tuple(sorted(x for x in mine if x[0] in self.scn.local_preds)))
        return tuple(out)

    @cached_property
    def base_resources(self) -> tuple[str, ...]:
        return tuple(r for r in self.scn.resources if not is_promise_token(r))

    @cached_property
    def orphan_keys(self) -> tuple[tuple[tuple[int, int], ...], ...]:
        """Per agent, the (slot, template) promises that can outlive their goal."""
        o = self.scn.options
        out = []
        for a in range(len(self.scn.agents)):
            keys = []
            for i in self.scn.agent_slots[a]:
                for k, t in enumerate(self.scn.slots[i].promises):
                    if o.bug_keep_promises_on_failure or (t.dni and o.semantics == "cx"):
                        keys.append((i, k))
            out.append(tuple(keys))
        return tuple(out)

    @cached_property
    def max_plan(self) -> int:
        return max([len(p.actions) for s in self.scn.slots for p in s.plans] + [1])

    def _slot_atoms(self, i: int) -> set[Atom]:
        s = self.scn.slots[i]
        out = set(atoms(s.precondition)) | {t.atom for t in s.promises}
        if s.binding is not None:
            out |= atoms(s.binding)
        for p in s.plans:
            if p.when is not None:
                out |= atoms(p.when)
            for act in p.actions:
                out |= atoms(act.condition) | act.adds | act.deletes
        return out

    def _universe(self) -> set[Atom]:
        out = set(self.scn.init_shared) | set(atoms(self.scn.end_condition))
        for i in range(len(self.scn.slots)):
            out |= self._slot_atoms(i)
        return out

    def check_supported(self) -> None:
        for s in self.scn.slots:
            for p in s.plans:
                for act in p.actions:
                    if act.timer_effects:
                        raise Unsupported(f"action {act.action} has delayed (timer) effects; the "
                                          "encoding does not cover them (the Dec-2021 machine "
                                          "timer): simulate this configuration instead")
        if self.max_plan >= 15:
            raise Unsupported("plans of 15 or more actions are not encoded")
        if self.scn.spec.horizon >= NONE_TIME // 2:
            raise Unsupported(f"horizon must be below {NONE_TIME // 2}")


# --------------------------------------------------------------------------------------------
# Variables of one state
# --------------------------------------------------------------------------------------------

class StateVars:
    """The z3 constants of state `i` (names end in @i)."""

    def __init__(self, lay: Layout, i: int) -> None:
        self.lay, self.i = lay, i
        self.cache: dict = {}
        scn = lay.scn
        n = len(scn.agents)
        T, S = TIME_BITS, lay.slot_bits
        bv = lambda name, w: z3.BitVec(f"{name}@{i}", w)  # noqa: E731
        b = lambda name: z3.Bool(f"{name}@{i}")  # noqa: E731
        self.now = bv("now", T)
        self.ended = b("ended")
        self.fact = {x: b(f"fact{atom_name(x)}") for x in lay.shared_atoms}
        self.local = [{x: b(f"local{a}{atom_name(x)}") for x in lay.local_atoms[a]} for a in range(n)]
        self.phase = [bv(f"phase{a}", 3) for a in range(n)]
        self.cycle_start = [bv(f"cycle_start{a}", T) for a in range(n)]
        self.burst_at = [bv(f"burst_at{a}", T) for a in range(n)]
        self.cand = [{s: b(f"cand{a}_{s}") for s in scn.agent_slots[a]} for a in range(n)]
        self.has_goal = [b(f"has_goal{a}") for a in range(n)]
        self.gslot = [bv(f"gslot{a}", S) for a in range(n)]
        self.gmode = [bv(f"gmode{a}", 4) for a in range(n)]
        self.gout = [bv(f"gout{a}", 2) for a in range(n)]
        self.gfat = [bv(f"gfat{a}", T) for a in range(n)]
        self.gdat = [bv(f"gdat{a}", T) for a in range(n)]
        self.gpb = [b(f"gpb{a}") for a in range(n)]
        self.gpfrom = [bv(f"gpfrom{a}", T) for a in range(n)]
        self.from_cur = [[b(f"from_cur{a}_{c}") for c in range(n)] for a in range(n)]
        self.from_slot = [[bv(f"from_slot{a}_{c}", S) for c in range(n)] for a in range(n)]
        self.from_fat = [[bv(f"from_fat{a}_{c}", T) for c in range(n)] for a in range(n)]
        self.req = [{r: b(f"req{a}_{r}") for r in scn.resources} for a in range(n)]
        self.acq = [{r: b(f"acq{a}_{r}") for r in scn.resources} for a in range(n)]
        self.delayed = [{r: b(f"delayed{a}_{r}") for r in lay.base_resources} for a in range(n)]
        self.variant = [bv(f"variant{a}", 4) for a in range(n)]
        self.pos = [bv(f"pos{a}", 4) for a in range(n)]
        self.running = [b(f"running{a}") for a in range(n)]
        self.ends_at = [bv(f"ends_at{a}", T) for a in range(n)]
        self.waiting = [bv(f"waiting{a}", T) for a in range(n)]
        self.owner = {r: bv(f"owner_{r}", lay.agent_bits) for r in scn.resources}
        self.orphan = [{k: (b(f"orph{a}_{k[0]}_{k[1]}"), bv(f"orph_valid{a}_{k[0]}_{k[1]}", T),
                            bv(f"orph_fat{a}_{k[0]}_{k[1]}", T))
                        for k in lay.orphan_keys[a]} for a in range(n)]

    def all_vars(self) -> dict[str, z3.ExprRef]:
        """Every variable by its base name (without @i): the frame is over exactly these."""
        out: dict[str, z3.ExprRef] = {"now": self.now, "ended": self.ended}
        for k, v in self.fact.items():
            out[f"fact{atom_name(k)}"] = v
        for a, d in enumerate(self.local):
            for k, v in d.items():
                out[f"local{a}{atom_name(k)}"] = v
        for name in ("phase", "cycle_start", "burst_at", "has_goal", "gslot", "gmode", "gout",
                     "gfat", "gdat", "gpb", "gpfrom", "variant", "pos", "running", "ends_at",
                     "waiting"):
            for a, v in enumerate(getattr(self, name)):
                out[f"{name}{a}"] = v
        for a, d in enumerate(self.cand):
            out.update({f"cand{a}_{s}": v for s, v in d.items()})
        for name in ("from_cur", "from_slot", "from_fat"):
            for a, row in enumerate(getattr(self, name)):
                out.update({f"{name}{a}_{c}": v for c, v in enumerate(row)})
        for name in ("req", "acq", "delayed"):
            for a, d in enumerate(getattr(self, name)):
                out.update({f"{name}{a}_{r}": v for r, v in d.items()})
        out.update({f"owner_{r}": v for r, v in self.owner.items()})
        for a, d in enumerate(self.orphan):
            for (s, k), (p, val, fat) in d.items():
                out[f"orph{a}_{s}_{k}"] = p
                out[f"orph_valid{a}_{s}_{k}"] = val
                out[f"orph_fat{a}_{s}_{k}"] = fat
        return out


def atom_name(x: Atom) -> str:
    return "(" + " ".join((x[0],) + tuple(x[1])) + ")"


# --------------------------------------------------------------------------------------------
# Executive state <-> values
# --------------------------------------------------------------------------------------------

def _t(v: int) -> int:
    return NONE_TIME if v < 0 else v


def _untime(v: int) -> int:
    return -1 if v == NONE_TIME else v


def encode_state(lay: Layout, s: State) -> dict[str, object]:
    """The variable values (by base name) of an executive state."""
    scn = lay.scn
    n = len(scn.agents)
    out: dict[str, object] = {"now": s.now, "ended": s.ended}
    for x in lay.shared_atoms:
        out[f"fact{atom_name(x)}"] = x in s.shared_facts
    for a, ag in enumerate(s.agents):
        for x in lay.local_atoms[a]:
            out[f"local{a}{atom_name(x)}"] = x in ag.local_facts
        out[f"phase{a}"] = int(ag.phase)
        out[f"cycle_start{a}"] = _t(ag.cycle_start)
        out[f"burst_at{a}"] = _t(ag.burst_at)
        for sl in scn.agent_slots[a]:
            out[f"cand{a}_{sl}"] = sl in ag.candidates
        out.update(_encode_goal(lay, a, ag.goal))
        orph = {(p.goal.slot, p.template): p for p in ag.orphans}
        for key in lay.orphan_keys[a]:
            p = orph.pop(key, None)
            out[f"orph{a}_{key[0]}_{key[1]}"] = p is not None
            out[f"orph_valid{a}_{key[0]}_{key[1]}"] = 0 if p is None else p.valid_at
            out[f"orph_fat{a}_{key[0]}_{key[1]}"] = 0 if p is None else p.goal.formulated_at
        if orph:
            raise Unsupported(f"agent {scn.agents[a]} holds promises the layout has no room for")
    owners = dict(s.locks)
    for r in scn.resources:
        out[f"owner_{r}"] = owners.get(r, n)
    return out


def _encode_goal(lay: Layout, a: int, g: Goal | None) -> dict[str, object]:
    scn = lay.scn
    n = len(scn.agents)
    out: dict[str, object] = {
        f"has_goal{a}": g is not None, f"gslot{a}": 0 if g is None else g.slot,
        f"gmode{a}": 0 if g is None else int(g.mode), f"gout{a}": 0 if g is None else int(g.outcome),
        f"gfat{a}": 0 if g is None else g.formulated_at,
        f"gdat{a}": 0 if g is None else _t(g.dispatched_at),
        f"gpb{a}": False if g is None else g.promise_based,
        f"gpfrom{a}": 0 if g is None else _t(g.promised_from),
        f"variant{a}": 0 if g is None else g.plan_variant, f"pos{a}": 0 if g is None else g.pos,
        f"running{a}": False if g is None else g.running,
        f"ends_at{a}": 0 if g is None else _t(g.ends_at),
        f"waiting{a}": 0 if g is None else _t(g.waiting_since)}
    if g is not None and g.plan_variant < 0 and g.plan:
        raise Unsupported("a goal expanded by a planner cannot be encoded (plan library only)")
    if g is not None and g.plan_variant < 0:
        out[f"variant{a}"] = NO_PLAN
    refs = {} if g is None else {ref.agent: ref for ref in g.from_goals}
    for c in range(n):
        ref = refs.get(c)
        out[f"from_cur{a}_{c}"] = ref is not None
        out[f"from_slot{a}_{c}"] = 0 if ref is None else ref.slot
        out[f"from_fat{a}_{c}"] = 0 if ref is None else ref.formulated_at
    for r in scn.resources:
        out[f"req{a}_{r}"] = g is not None and r in g.required
        out[f"acq{a}_{r}"] = g is not None and r in g.acquired
    for r in lay.base_resources:
        out[f"delayed{a}_{r}"] = g is not None and r in g.delayed
    return out


def decode_state(lay: Layout, val: Mapping[str, object]) -> State:
    """The executive state whose encoding is `val` (values by base name)."""
    scn = lay.scn
    n = len(scn.agents)
    agents = []
    for a in range(n):
        local = frozenset(x for x in lay.local_atoms[a] if val[f"local{a}{atom_name(x)}"])
        cands = frozenset(sl for sl in scn.agent_slots[a] if val[f"cand{a}_{sl}"])
        orphans = frozenset(_decode_orphan(lay, val, a, key) for key in lay.orphan_keys[a]
                            if val[f"orph{a}_{key[0]}_{key[1]}"])
        agents.append(AgentState(Phase(int(val[f"phase{a}"])), _untime(int(val[f"cycle_start{a}"])),
                                 _untime(int(val[f"burst_at{a}"])), cands, _decode_goal(lay, val, a),
                                 local, orphans))
    facts = frozenset(x for x in lay.shared_atoms if val[f"fact{atom_name(x)}"])
    locks = frozenset((r, int(val[f"owner_{r}"])) for r in scn.resources
                      if int(val[f"owner_{r}"]) < n)
    return State(int(val["now"]), facts, tuple(agents), locks, frozenset(), bool(val["ended"]))


def _decode_orphan(lay: Layout, val: Mapping[str, object], a: int, key: tuple[int, int]) -> Promise:
    s, k = key
    t = lay.scn.slots[s].promises[k]
    fat = int(val[f"orph_fat{a}_{s}_{k}"])
    return Promise(GoalRef(a, s, fat), k, t.atom, t.negated, int(val[f"orph_valid{a}_{s}_{k}"]), t.dni)


def _decode_goal(lay: Layout, val: Mapping[str, object], a: int) -> Goal | None:
    if not val[f"has_goal{a}"]:
        return None
    scn = lay.scn
    refs = frozenset(GoalRef(c, int(val[f"from_slot{a}_{c}"]), int(val[f"from_fat{a}_{c}"]))
                     for c in range(len(scn.agents)) if val[f"from_cur{a}_{c}"])
    return Goal(int(val[f"gslot{a}"]), Mode(int(val[f"gmode{a}"])), Outcome(int(val[f"gout{a}"])),
                int(val[f"gfat{a}"]), _untime(int(val[f"gdat{a}"])), refs, bool(val[f"gpb{a}"]),
                _untime(int(val[f"gpfrom{a}"])),
                frozenset(r for r in scn.resources if val[f"req{a}_{r}"]),
                frozenset(r for r in scn.resources if val[f"acq{a}_{r}"]),
                frozenset(r for r in lay.base_resources if val[f"delayed{a}_{r}"]),
                -1 if int(val[f"variant{a}"]) == NO_PLAN else int(val[f"variant{a}"]), int(val[f"pos{a}"]), bool(val[f"running{a}"]),
                _untime(int(val[f"ends_at{a}"])), _untime(int(val[f"waiting{a}"])))


def model_values(sv: StateVars, model: z3.ModelRef) -> dict[str, object]:
    """Read a state's values out of a z3 model (unconstrained variables read as 0/false)."""
    out: dict[str, object] = {}
    for name, v in sv.all_vars().items():
        x = model.eval(v, model_completion=True)
        out[name] = z3.is_true(x) if z3.is_bool(v) else x.as_long()
    return out


def state_equals(sv: StateVars, values: Mapping[str, object]) -> z3.BoolRef:
    """The state predicate 'the variables of sv have exactly these values'."""
    eqs = []
    for name, v in sv.all_vars().items():
        x = values[name]
        eqs.append(v == (z3.BoolVal(bool(x)) if z3.is_bool(v) else z3.BitVecVal(int(x), v.size())))
    return z3.And(eqs)


__all__ = ["Layout", "StateVars", "encode_state", "decode_state", "model_values", "state_equals",
           "Unsupported", "TIME_BITS", "NONE_TIME", "GNode"]
