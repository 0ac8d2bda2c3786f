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

from promisecheck.model.errors import InputError, PromisecheckError
from promisecheck.model.formula import Atom, atoms
from promisecheck.model.scenario import Scenario, is_promise_token
from promisecheck.model.state import AgentState, Goal, GoalRef, Mode, Outcome, Phase, Promise, State
from promisecheck.model.steps import STEPS


class Unsupported(InputError):
    """The scenario uses a feature the encoding does not cover, or a quantity that does not
    fit (it says which): bad input for the symbolic engines, never a silent wrap."""

    def __init__(self, message: str, *, source: str = "encoding") -> None:
        super().__init__(message, source=source)


def bits_for(n: int) -> int:
    """Enough bits for every value 0..n."""
    return max(1, n.bit_length())


# --------------------------------------------------------------------------------------------
# Bit widths, derived in one place
# --------------------------------------------------------------------------------------------

def time_constants(scn: Scenario) -> dict[str, int]:
    """The largest constant of each kind that the encoding adds to a stored time."""
    acts = [act for s in scn.slots for p in s.plans for act in p.actions]
    return {"promise offset": max([t.offset for s in scn.slots for t in s.promises] + [0]),
            "lookahead": max(list(scn.lookaheads) + [0]),
            "action duration": max([act.duration[1] for act in acts] + [0]),
            "pending timeout": max([act.pending_timeout or 0 for act in acts] + [0]),
            "reformulation wait": scn.options.reformulate_after,
            "latency": scn.options.latency}


def max_jump(scn: Scenario) -> int:
    """The longest time one advance_time can jump: to a promise's valid-at + 1 (or its entry
    into a lookahead window, no later), an action's end (start + duration + 1), a pending
    timeout, or a MAINTAIN's reformulation (cycle start + wait + 1)."""
    c = time_constants(scn)
    return max(c["promise offset"] + 1, c["action duration"] + 1, c["pending timeout"],
               c["reformulation wait"] + 1, 1)


def horizon_for_depth(scn: Scenario, depth: int) -> int:
    """The latest `now` of any state reachable in `depth` steps from time 0."""
    return depth * max_jump(scn)


@dataclass(frozen=True)
class Widths:
    """Every bit width of the encoding.  `time` holds every time of a state whose `now` is at
    most `max_now`, and every sum the transition computes from one (now + the largest
    constant + one jump), below `none_time`, the canonical "no time" value: no time wraps."""
    max_now: int
    time: int
    slot: int
    agent: int
    pos: int
    variant: int
    res: int
    mode: int = bits_for(max(Mode))
    outcome: int = bits_for(max(Outcome))
    phase: int = bits_for(max(Phase))
    kind: int = bits_for(len(STEPS) - 1)

    @property
    def none_time(self) -> int:
        return (1 << self.time) - 1

    @property
    def no_plan(self) -> int:
        """The plan variant of a goal whose expansion failed (executive: -1)."""
        return (1 << self.variant) - 1


def widths_for(scn: Scenario, max_now: int) -> Widths:
    """The widths for states up to `max_now`; Unsupported for what cannot be encoded."""
    if max_now < 0:
        raise Unsupported(f"the horizon must be >= 0, got {max_now}")
    if any(t.offset < 0 for s in scn.slots for t in s.promises):
        raise Unsupported("promise offsets below 0 are not encoded", source=scn.spec.source)
    largest = max_now + max(time_constants(scn).values()) + max_jump(scn) + 1
    plans = [len(p.actions) for s in scn.slots for p in s.plans] + [1]
    variants = max([len(s.plans) for s in scn.slots] + [1])
    return Widths(max_now, bits_for(largest + 1), bits_for(max(len(scn.slots) - 1, 0)),
                  bits_for(len(scn.agents)), bits_for(max(plans)), bits_for(variants),
                  bits_for(max(len(scn.resources) - 1, 0)))


MONITOR_PREFIX = "ach"
"""Base names of the history variables: no step writes them; the transition sets each after
the step from the next state (a ghost monitor for promises_achieved)."""

DEFAULT_MAX_NOW = (1 << 15) - 1
"""The horizon of an encoding built without one (the engines derive theirs from the depth):
states up to this time, or the scenario's own horizon if that is later."""


@dataclass(frozen=True)
class Layout:
    """Which variables exist for a scenario, and their widths (for states up to `max_now`;
    default: DEFAULT_MAX_NOW or the scenario's horizon, whichever is later)."""
    scn: Scenario
    max_now: int | None = None

    @cached_property
    def w(self) -> Widths:
        default = max(DEFAULT_MAX_NOW, self.scn.spec.horizon)
        return widths_for(self.scn, default if self.max_now is None else self.max_now)
    @cached_property
    def names(self) -> StateVars:
        """The variables of state 0, used to address values by variable in encode/decode."""
        return StateVars(self, 0)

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
        self.w  # noqa: B018 - derives the widths, raising Unsupported for what cannot fit
        for s in self.scn.slots:
            for p in s.plans:
                for act in p.actions:
                    if act.timer_effects:
                        raise Unsupported(f"action {act.action} has delayed (timer) effects; the "
                                          "encoding does not cover them (the Dec-2021 machine "
                                          "timer): simulate this configuration instead",
                                          source=self.scn.spec.source)


# --------------------------------------------------------------------------------------------
# Variables of one state
# --------------------------------------------------------------------------------------------

class EncodingError(PromisecheckError):
    """The encoding was built wrongly: an effect writes a name that is no state variable."""


def atom_name(x: Atom) -> str:
    return "(" + " ".join((x[0],) + tuple(x[1])) + ")"


class StateVars:
    """The z3 constants of state `i` (names end in @i).  Every state variable is declared
    here, once, with its width; everything else addresses a variable through these
    attributes, so a misspelt variable is an AttributeError, not a silently dropped effect."""

    def __init__(self, lay: Layout, i: int) -> None:
        self.lay, self.i = lay, i
        self.cache: dict = {}
        self._vars: dict[str, z3.ExprRef] = {}
        self._ids: dict[int, str] = {}
        self._objects: dict[int, str] = {}   # by Python id: the variables live as long as this
        scn, w = lay.scn, lay.w
        agents = range(len(scn.agents))
        self.now = self._bv("now", w.time)
        self.ended = self._bool("ended")
        self.fact = {x: self._bool(f"fact{atom_name(x)}") for x in lay.shared_atoms}
        self.local = [{x: self._bool(f"local{a}{atom_name(x)}") for x in lay.local_atoms[a]}
                      for a in agents]
        self.phase = [self._bv(f"phase{a}", w.phase) for a in agents]
        self.cycle_start = [self._bv(f"cycle_start{a}", w.time) for a in agents]
        self.burst_at = [self._bv(f"burst_at{a}", w.time) for a in agents]
        self.cand = [{s: self._bool(f"cand{a}_{s}") for s in scn.agent_slots[a]} for a in agents]
        self._goal_vars(agents)
        self.owner = {r: self._bv(f"owner_{r}", w.agent) for r in scn.resources}
        self.orphan = [{k: (self._bool(f"orph{a}_{k[0]}_{k[1]}"),
                            self._bv(f"orph_valid{a}_{k[0]}_{k[1]}", w.time),
                            self._bv(f"orph_fat{a}_{k[0]}_{k[1]}", w.time))
                        for k in lay.orphan_keys[a]} for a in agents]

    def _goal_vars(self, agents: range) -> None:
        """The variables of each agent's current goal (executive `Goal`)."""
        scn, w = self.lay.scn, self.lay.w
        bv, b = self._bv, self._bool
        self.has_goal = [b(f"has_goal{a}") for a in agents]
        self.gslot = [bv(f"gslot{a}", w.slot) for a in agents]
        self.gmode = [bv(f"gmode{a}", w.mode) for a in agents]
        self.gout = [bv(f"gout{a}", w.outcome) for a in agents]
        self.gfat = [bv(f"gfat{a}", w.time) for a in agents]
        self.gdat = [bv(f"gdat{a}", w.time) for a in agents]
        self.gpb = [b(f"gpb{a}") for a in agents]
        self.gpfrom = [bv(f"gpfrom{a}", w.time) for a in agents]
        self.from_cur = [[b(f"from_cur{a}_{c}") for c in agents] for a in agents]
        self.from_slot = [[bv(f"from_slot{a}_{c}", w.slot) for c in agents] for a in agents]
        self.from_fat = [[bv(f"from_fat{a}_{c}", w.time) for c in agents] for a in agents]
        self.req = [{r: b(f"req{a}_{r}") for r in scn.resources} for a in agents]
        self.acq = [{r: b(f"acq{a}_{r}") for r in scn.resources} for a in agents]
        self.pend = [{r: b(f"pend{a}_{r}") for r in scn.resources} for a in agents]
        self.lrej = [b(f"lrej{a}") for a in agents]
        self.ach = [{(sl, k): b(f"ach{a}_{sl}_{k}") for sl in scn.agent_slots[a]
                     for k in range(len(scn.slots[sl].promises))} for a in agents]
        # Goal.achieved: history (monitor) variables, set by the transition as a whole after
        # the step (Encoding.monitor), never by a step's writes (MONITOR_PREFIX).
        self.delayed = [{r: b(f"delayed{a}_{r}") for r in self.lay.base_resources} for a in agents]
        self.variant = [bv(f"variant{a}", w.variant) for a in agents]
        self.pos = [bv(f"pos{a}", w.pos) for a in agents]
        self.running = [b(f"running{a}") for a in agents]
        self.ends_at = [bv(f"ends_at{a}", w.time) for a in agents]
        self.waiting = [bv(f"waiting{a}", w.time) for a in agents]
        self.asked = [bv(f"asked{a}", w.time) for a in agents]

    def _bv(self, name: str, width: int) -> z3.BitVecRef:
        return self._declare(name, z3.BitVec(f"{name}@{self.i}", width))

    def _bool(self, name: str) -> z3.BoolRef:
        return self._declare(name, z3.Bool(f"{name}@{self.i}"))

    def _declare(self, name: str, var: z3.ExprRef) -> z3.ExprRef:
        if name in self._vars:
            raise EncodingError(f"state variable {name} declared twice")
        self._vars[name] = var
        self._ids[var.get_id()] = name
        self._objects[id(var)] = name
        return var

    def all_vars(self) -> dict[str, z3.ExprRef]:
        """Every variable by its base name (without @i): the frame is over exactly these."""
        return dict(self._vars)

    def name_of(self, var: z3.ExprRef) -> str:
        """The base name of one of this state's variables; EncodingError for anything else."""
        name = self._objects.get(id(var))
        if name is not None and self._vars[name] is var:    # the declared object itself
            return name
        name = self._ids.get(var.get_id()) if isinstance(var, z3.ExprRef) else None
        if name is None:
            raise EncodingError(f"{var} is not a variable of state {self.i}")
        return name


def coerce(var: z3.ExprRef, value: object) -> z3.ExprRef:
    """`value` as a term of `var`'s sort: Python bools and ints become constants (an int that
    does not fit the width is an error, not a wrap); z3 terms must have the sort already."""
    if isinstance(value, z3.ExprRef):
        if not value.sort().eq(var.sort()):
            raise EncodingError(f"{var}: a value of sort {value.sort()} for a {var.sort()}")
        return value
    if z3.is_bool(var):
        if not isinstance(value, bool):
            raise EncodingError(f"{var}: {value!r} is not a Boolean")
        return z3.BoolVal(value)
    if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value < (1 << var.size()):
        raise EncodingError(f"{var}: {value!r} does not fit {var.size()} bits")
    return z3.BitVecVal(value, var.size())


class Writes:
    """What one step writes: variables of state i → their values in state i+1, keyed by base
    name.  Writing anything that is not a variable of state i raises EncodingError."""

    def __init__(self, v: StateVars) -> None:
        self.v = v
        self.values: dict[str, z3.ExprRef] = {}

    def __setitem__(self, var: z3.ExprRef, value: object) -> None:
        self.values[self.v.name_of(var)] = coerce(var, value)

    def update(self, other: "Writes") -> "Writes":
        self.values.update(other.values)
        return self

    def names(self) -> set[str]:
        return set(self.values)


class Assignment:
    """Concrete values of one state's variables, addressed by the variables of a template
    StateVars; `values` is the plain dict by base name (what `state_equals` takes)."""

    def __init__(self, v: StateVars, values: Mapping[str, object] | None = None) -> None:
        self.v = v
        self.values: dict[str, object] = dict(values or {})

    def __setitem__(self, var: z3.ExprRef, value: object) -> None:
        self.values[self.v.name_of(var)] = value

    def __getitem__(self, var: z3.ExprRef) -> object:
        return self.values[self.v.name_of(var)]


# --------------------------------------------------------------------------------------------
# Executive state <-> values
# --------------------------------------------------------------------------------------------

def encode_state(lay: Layout, s: State) -> dict[str, object]:
    """The variable values (by base name) of an executive state; Unsupported when a time of
    the state is past the layout's horizon or a promise has no room in it."""
    if not 0 <= s.now <= lay.w.max_now:
        raise Unsupported(f"time {s.now} is past the encoding's horizon {lay.w.max_now}")
    scn, v = lay.scn, lay.names
    out = Assignment(v)
    out[v.now], out[v.ended] = s.now, s.ended
    for x in lay.shared_atoms:
        out[v.fact[x]] = x in s.shared_facts
    for a, ag in enumerate(s.agents):
        for x in lay.local_atoms[a]:
            out[v.local[a][x]] = x in ag.local_facts
        out[v.phase[a]] = int(ag.phase)
        out[v.cycle_start[a]] = _time(lay, ag.cycle_start)
        out[v.burst_at[a]] = _time(lay, ag.burst_at)
        for sl in scn.agent_slots[a]:
            out[v.cand[a][sl]] = sl in ag.candidates
        _encode_goal(lay, out, a, ag.goal)
        _encode_orphans(lay, out, a, ag.orphans)
    owners = dict(s.locks)
    for r in scn.resources:
        out[v.owner[r]] = owners.get(r, len(scn.agents))
    return out.values


def _time(lay: Layout, t: int) -> int:
    """-1 ("no time") is the canonical all-ones value; any other time must lie below it."""
    if t < 0:
        return lay.w.none_time
    if t >= lay.w.none_time:
        raise Unsupported(f"time {t} does not fit the encoding's {lay.w.time}-bit times")
    return t


def _untime(lay: Layout, t: int) -> int:
    return -1 if t == lay.w.none_time else t


def _encode_orphans(lay: Layout, out: Assignment, a: int, orphans: frozenset[Promise]) -> None:
    v = lay.names
    orph = {(p.goal.slot, p.template): p for p in orphans}
    for key in lay.orphan_keys[a]:
        p = orph.pop(key, None)
        flag, valid, fat = v.orphan[a][key]
        out[flag] = p is not None
        out[valid] = 0 if p is None else _time(lay, p.valid_at)
        out[fat] = 0 if p is None else _time(lay, p.goal.formulated_at)
    if orph:
        raise Unsupported(f"agent {lay.scn.agents[a]} holds promises the layout has no room for")


def _encode_goal(lay: Layout, out: Assignment, a: int, g: Goal | None) -> None:
    """The goal's variables; with no goal, the canonical zero values."""
    scn, v = lay.scn, lay.names
    if g is not None and g.plan_variant < 0 and g.plan:
        raise Unsupported("a goal expanded by a planner cannot be encoded (plan library only)")
    none = g is None
    out[v.has_goal[a]] = not none
    out[v.gslot[a]] = 0 if none else g.slot
    out[v.gmode[a]] = 0 if none else int(g.mode)
    out[v.gout[a]] = 0 if none else int(g.outcome)
    out[v.gfat[a]] = 0 if none else _time(lay, g.formulated_at)
    out[v.gdat[a]] = 0 if none else _time(lay, g.dispatched_at)
    out[v.gpb[a]] = False if none else g.promise_based
    out[v.gpfrom[a]] = 0 if none else _time(lay, g.promised_from)
    out[v.variant[a]] = 0 if none else (lay.w.no_plan if g.plan_variant < 0 else g.plan_variant)
    out[v.pos[a]] = 0 if none else g.pos
    out[v.running[a]] = False if none else g.running
    out[v.ends_at[a]] = 0 if none else _time(lay, g.ends_at)
    out[v.waiting[a]] = 0 if none else _time(lay, g.waiting_since)
    out[v.lrej[a]] = False if none else g.lock_rejected
    out[v.asked[a]] = 0 if none else _time(lay, g.asked_at)
    for (sl, k), var in v.ach[a].items():
        out[var] = not none and g.slot == sl and k in g.achieved
    refs = {} if none else {ref.agent: ref for ref in g.from_goals}
    for c in range(len(scn.agents)):
        ref = refs.get(c)
        out[v.from_cur[a][c]] = ref is not None
        out[v.from_slot[a][c]] = 0 if ref is None else ref.slot
        out[v.from_fat[a][c]] = 0 if ref is None else _time(lay, ref.formulated_at)
    for r in scn.resources:
        out[v.req[a][r]] = not none and r in g.required
        out[v.acq[a][r]] = not none and r in g.acquired
        out[v.pend[a][r]] = not none and r in g.pending
    for r in lay.base_resources:
        out[v.delayed[a][r]] = not none and r in g.delayed


def decode_state(lay: Layout, val: Mapping[str, object]) -> State:
    """The executive state whose encoding is `val` (values by base name)."""
    scn, v = lay.scn, lay.names
    x = Assignment(v, val)
    n = len(scn.agents)
    agents = []
    for a in range(n):
        local = frozenset(f for f in lay.local_atoms[a] if x[v.local[a][f]])
        cands = frozenset(sl for sl in scn.agent_slots[a] if x[v.cand[a][sl]])
        orphans = frozenset(_decode_orphan(lay, x, a, key) for key in lay.orphan_keys[a]
                            if x[v.orphan[a][key][0]])
        agents.append(AgentState(Phase(int(x[v.phase[a]])), _untime(lay, int(x[v.cycle_start[a]])),
                                 _untime(lay, int(x[v.burst_at[a]])), cands,
                                 _decode_goal(lay, x, a), local, orphans))
    facts = frozenset(f for f in lay.shared_atoms if x[v.fact[f]])
    locks = frozenset((r, int(x[v.owner[r]])) for r in scn.resources if int(x[v.owner[r]]) < n)
    return State(int(x[v.now]), facts, tuple(agents), locks, frozenset(), bool(x[v.ended]))


def _decode_orphan(lay: Layout, x: Assignment, a: int, key: tuple[int, int]) -> Promise:
    s, k = key
    t = lay.scn.slots[s].promises[k]
    _, valid, fat = lay.names.orphan[a][key]
    return Promise(GoalRef(a, s, int(x[fat])), k, t.atom, t.negated, int(x[valid]), t.dni)


def _decode_goal(lay: Layout, x: Assignment, a: int) -> Goal | None:
    v = lay.names
    if not x[v.has_goal[a]]:
        return None
    scn = lay.scn
    refs = frozenset(GoalRef(c, int(x[v.from_slot[a][c]]), int(x[v.from_fat[a][c]]))
                     for c in range(len(scn.agents)) if x[v.from_cur[a][c]])
    variant = int(x[v.variant[a]])
    return Goal(int(x[v.gslot[a]]), Mode(int(x[v.gmode[a]])), Outcome(int(x[v.gout[a]])),
                int(x[v.gfat[a]]), _untime(lay, int(x[v.gdat[a]])), refs, bool(x[v.gpb[a]]),
                _untime(lay, int(x[v.gpfrom[a]])),
                frozenset(r for r in scn.resources if x[v.req[a][r]]),
                frozenset(r for r in scn.resources if x[v.acq[a][r]]),
                frozenset(r for r in lay.base_resources if x[v.delayed[a][r]]),
                -1 if variant == lay.w.no_plan else variant, int(x[v.pos[a]]),
                bool(x[v.running[a]]), _untime(lay, int(x[v.ends_at[a]])),
                _untime(lay, int(x[v.waiting[a]])), (),
                frozenset(r for r in scn.resources if x[v.pend[a][r]]), bool(x[v.lrej[a]]),
                frozenset(k for (sl, k), var in v.ach[a].items()
                          if sl == int(x[v.gslot[a]]) and x[var]),
                _untime(lay, int(x[v.asked[a]])))


def model_values(sv: StateVars, model: z3.ModelRef) -> dict[str, object]:
    """Read a state's values out of a z3 model (unconstrained variables read as 0/false)."""
    out: dict[str, object] = {}
    for name, v in sv.all_vars().items():
        x = model.eval(v, model_completion=True)
        out[name] = z3.is_true(x) if z3.is_bool(v) else x.as_long()
    return out


def state_equals(sv: StateVars, values: Mapping[str, object]) -> z3.BoolRef:
    """The state predicate 'the variables of sv have exactly these values'."""
    return conjunction([equals(v, coerce_cached(v, values[name]))
                        for name, v in sv.all_vars().items()])


# A closed set's certificate builds two predicates of this kind per state, over every variable
# (about 900 on Xenonite 2 × 2): through z3.And and `==`, which cast and check each argument
# in Python, that took 18 ms a state, longer than z3 then takes to use it.  These build the
# same terms with z3's C API directly.
def conjunction(terms: list[z3.BoolRef]) -> z3.BoolRef:
    """z3.And(terms) for Boolean terms of one context (True when there are none)."""
    if not terms:
        return z3.BoolVal(True)
    if len(terms) == 1:
        return terms[0]
    ctx = terms[0].ctx
    args = (z3.Ast * len(terms))(*[t.as_ast() for t in terms])
    return z3.BoolRef(z3.Z3_mk_and(ctx.ref(), len(terms), args), ctx)


def equals(a: z3.ExprRef, b: z3.ExprRef) -> z3.BoolRef:
    """a == b for terms of one sort (the caller's to ensure)."""
    ctx = a.ctx
    return z3.BoolRef(z3.Z3_mk_eq(ctx.ref(), a.as_ast(), b.as_ast()), ctx)


_CONSTANTS: dict[tuple[int, int], z3.ExprRef] = {}


def coerce_cached(var: z3.ExprRef, value: object) -> z3.ExprRef:
    """`coerce`, with the constants of the main context kept (a state predicate uses few)."""
    if not isinstance(value, int) or var.ctx is not z3.main_ctx():
        return coerce(var, value)
    if z3.is_bool(var) != isinstance(value, bool):
        return coerce(var, value)           # its error
    key = (value, -1) if isinstance(value, bool) else (value, var.size())
    got = _CONSTANTS.get(key)
    if got is None:
        got = _CONSTANTS[key] = coerce(var, value)
    return got


__all__ = ["Layout", "StateVars", "Widths", "Writes", "Assignment", "encode_state",
           "decode_state", "model_values", "state_equals", "Unsupported", "EncodingError",
           "widths_for", "horizon_for_depth", "max_jump", "atom_name", "MONITOR_PREFIX",
           "conjunction", "equals", "coerce_cached"]
