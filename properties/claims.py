"""The claims, each stated once: a concrete check on executive states or steps, and the same
claim as a z3 formula over the encoding's variables ("bad" = the claim is violated).

A state claim is violated in a state; a step claim is violated by one transition.
"""
from __future__ import annotations

import itertools
import re
from dataclasses import dataclass
from typing import Callable

import networkx as nx
import z3

from promisecheck.encodings.formula_z3 import z3_all as _and
from promisecheck.encodings.formula_z3 import z3_any as _or
from promisecheck.encodings.transition import Encoding
from promisecheck.model.executive import (
    goal_promises,
    goal_ref,
    is_deadlocked,
    next_action,
    promise_stands,
    promises,
    view,
)
from promisecheck.model.formula import holds
from promisecheck.model.scenario import Scenario
from promisecheck.model.state import Mode, Outcome, Phase, State, Step


@dataclass(frozen=True)
class Claim:
    name: str
    kind: str  # "state" | "step"
    doc: str
    concrete: Callable
    symbolic: Callable

    def at(self, enc: Encoding, i: int) -> z3.BoolRef:
        """`symbolic(enc, i)`, built once at i = 0 and renamed to state/transition i."""
        return enc.instance(("claim", self.name, self.kind), lambda j: self.symbolic(enc, j), i)


# ============================================================================ deadlock_freedom
def deadlock_concrete(scn: Scenario, s: State) -> str | None:
    """deadlock_freedom: □ (¬final → some step but stall_agent is enabled).  A state that is
    not final, with nothing enabled, nothing running, no timer armed and no promise time
    ahead, is a deadlock."""
    if not is_deadlocked(scn, s):
        return None
    stuck = [f"{scn.agents[a]}: {scn.slots[ag.goal.slot].name} {Mode(ag.goal.mode).name}"
             for a, ag in enumerate(s.agents) if ag.goal is not None]
    return f"deadlock at t={s.now}: " + ("; ".join(stuck) or "no goal can be formulated")


def deadlock_symbolic(enc: Encoding, i: int) -> z3.BoolRef:
    return enc.deadlocked(enc.sv(i))


# ============================================================================ promise_graph_acyclic
def wait_for_graph(scn: Scenario, s: State) -> nx.DiGraph:
    """g → g′ when g was formulated from a promise of g′ (still g′'s current goal), or g (COMMITTED
    or DISPATCHED) requires a resource it has not acquired that g′ holds.  Nodes are agents'
    current goals."""
    g = nx.DiGraph()
    for a, ag in enumerate(s.agents):
        if ag.goal is not None:
            g.add_node(a, label=f"{scn.slots[ag.goal.slot].name}@{scn.agents[a]}")
    for a, ag in enumerate(s.agents):
        x = ag.goal
        if x is None:
            continue
        for ref in x.from_goals:
            y = s.agents[ref.agent].goal
            if y is not None and goal_ref(ref.agent, y) == ref:
                g.add_edge(a, ref.agent, why="formulated from its promise")
        if x.mode in (Mode.COMMITTED, Mode.DISPATCHED):
            for r in sorted(x.required - x.acquired):
                for b, bg in enumerate(s.agents):
                    if b != a and bg.goal is not None and r in bg.goal.acquired:
                        g.add_edge(a, b, why=f"waits for {r}")
    return g


def acyclic_concrete(scn: Scenario, s: State) -> str | None:
    """promise_graph_acyclic: the wait-for graph has no cycle; a violation names the cycle."""
    g = wait_for_graph(scn, s)
    try:
        cycle = nx.find_cycle(g)
    except nx.NetworkXNoCycle:
        return None
    parts = [f"{g.nodes[u]['label']} → {g.nodes[v]['label']} ({g.edges[u, v]['why']})" for u, v in cycle]
    return "wait-for cycle: " + "; ".join(parts)


def _edge(enc: Encoding, v, a: int, b: int) -> z3.BoolRef:
    formulated = z3.And(v.from_cur[a][b], v.has_goal[b], v.gslot[b] == v.from_slot[a][b],
                        v.gfat[b] == v.from_fat[a][b])
    if a == b:
        return z3.BoolVal(False)
    undecided = _or([v.gmode[a] == int(Mode.COMMITTED), v.gmode[a] == int(Mode.DISPATCHED)])
    waiting = z3.And(v.has_goal[a], undecided,
                     v.has_goal[b],
                     _or(z3.And(v.req[a][r], z3.Not(v.acq[a][r]), v.acq[b][r]) for r in enc.scn.resources))
    return z3.Or(formulated, waiting)


def acyclic_symbolic(enc: Encoding, i: int) -> z3.BoolRef:
    v = enc.sv(i)
    cycles = []
    n = enc.n
    for k in range(2, n + 1):
        for perm in itertools.permutations(range(n), k):
            if perm[0] != min(perm):
                continue
            cycles.append(_and(_edge(enc, v, perm[j], perm[(j + 1) % k]) for j in range(k)))
    return _or(cycles)


# ============================================================================ timeout_soundness
def timeout_state_concrete(scn: Scenario, s: State) -> str | None:
    """timeout_soundness (state part): no pending action waits past its timeout; no dangling
    promise (a promise that is not do-not-invalidate whose goal is no longer dispatched); no
    leaked lock (a lock whose owner's goal does not hold it)."""
    for a, ag in enumerate(s.agents):
        g = ag.goal
        if g is not None and g.mode == Mode.DISPATCHED and not g.running and ag.phase != Phase.STALLED:
            act = next_action(scn, g)
            if (act is not None and act.pending_timeout is not None
                    and s.now > g.waiting_since + act.pending_timeout
                    and not holds(act.condition, view(scn, s, a))):
                return f"{act.action} of {scn.slots[g.slot].name}@{scn.agents[a]} waits past its timeout"
        for p in ag.orphans:
            if promise_stands(scn, s, a, p.valid_at) and not (p.dni and scn.options.semantics == "cx"):
                return (f"dangling promise {p.atom} of {scn.slots[p.goal.slot].name}@{scn.agents[a]} "
                        f"after its goal ended")
    for r, o in sorted(s.locks):
        g = s.agents[o].goal
        if g is None or r not in g.acquired:
            return f"leaked lock {r} held by {scn.agents[o]} without a goal that holds it"
    return None


def timeout_step_concrete(scn: Scenario, s: State, st: Step, s2: State) -> str | None:
    """timeout_soundness (step part): no action starts while its precondition is false; no
    goal times out at or before the promised time it was formulated from (From at commit)."""
    if st.name == "start_action":
        g = s.agents[st.agent].goal
        act = next_action(scn, g)
        if not holds(act.condition, view(scn, s, st.agent)):
            return f"{act.action} started while its precondition is false"
    if st.name == "timeout_action":
        g = s.agents[st.agent].goal
        if g.promise_based and g.promised_from >= 0 and s.now <= g.promised_from:
            return (f"{scn.slots[g.slot].name}@{scn.agents[st.agent]} timed out at t={s.now}, "
                    f"before the promised time {g.promised_from} it was formulated from")
    return None


def timeout_state_symbolic(enc: Encoding, i: int) -> z3.BoolRef:
    v = enc.sv(i)
    bad = []
    for a in range(enc.n):
        bad.append(enc.times_out(v, a, strict=True))
        bad += [p.present for p in enc.orphan_promises(v, a)
                if not enc.survives_goal(z3.is_true(p.dni))]
    for r in enc.scn.resources:
        for o in range(enc.n):
            bad.append(z3.And(v.owner[r] == o, z3.Not(z3.And(v.has_goal[o], v.acq[o][r]))))
    return _or(bad)


def timeout_step_symbolic(enc: Encoding, i: int) -> z3.BoolRef:
    v, sel = enc.sv(i), enc.sel(i)
    bad = []
    for a in range(enc.n):
        started = enc.picked(sel, "start_action", a)
        bad.append(z3.And(started, z3.Not(enc.cond_holds(v, a))))
        timed = enc.picked(sel, "timeout_action", a)
        bad.append(z3.And(timed, v.gpb[a], v.gpfrom[a] != enc.none_time(), z3.ULE(v.now, v.gpfrom[a])))
    return _or(bad)


# ============================================================================ resources_held_exclusively
def exclusive_concrete(scn: Scenario, s: State) -> str | None:
    """resources_held_exclusively: □ no resource (PROMISE-r tokens included) is in the
    acquired set of two goals."""
    for a, b in itertools.combinations(range(len(s.agents)), 2):
        x, y = s.agents[a].goal, s.agents[b].goal
        if x is not None and y is not None and x.acquired & y.acquired:
            r = sorted(x.acquired & y.acquired)[0]
            return (f"{r} held by {scn.slots[x.slot].name}@{scn.agents[a]} and "
                    f"{scn.slots[y.slot].name}@{scn.agents[b]}")
    return None


def exclusive_symbolic(enc: Encoding, i: int) -> z3.BoolRef:
    v = enc.sv(i)
    return _or(z3.And(v.acq[a][r], v.acq[b][r]) for r in enc.scn.resources
               for a, b in itertools.combinations(range(enc.n), 2))


# ============================================================================ lifecycle_legal
_EDGES = {
    ("NONE", "U"): [("FORMULATED", "U")],
    ("FORMULATED", "U"): [("SELECTED", "U"), ("RETRACTED", "REJECTED")],
    ("SELECTED", "U"): [("EXPANDED", "U"), ("FINISHED", "FAILED")],
    ("EXPANDED", "U"): [("COMMITTED", "U")],
    ("COMMITTED", "U"): [("DISPATCHED", "U"), ("FINISHED", "REJECTED")],
    ("DISPATCHED", "U"): [("FINISHED", "COMPLETED"), ("FINISHED", "FAILED")],
}
for _o in ("COMPLETED", "FAILED", "REJECTED"):
    _EDGES[("FINISHED", _o)] = [("EVALUATED", _o)]
    _EDGES[("EVALUATED", _o)] = [("RETRACTED", _o)]
    _EDGES[("RETRACTED", _o)] = [("NONE", "U")]
_OUT = {"U": Outcome.UNKNOWN, "COMPLETED": Outcome.COMPLETED, "FAILED": Outcome.FAILED,
        "REJECTED": Outcome.REJECTED}


def legal_pairs() -> frozenset[tuple[tuple[int, int], tuple[int, int]]]:
    """The CX's mode transitions (docs/cx.md §2.3: D1, D2, D5) closed under sequencing within
    one macro-step: reflexive, transitive, never through deletion and re-creation."""
    out = set()
    for start in _EDGES:
        seen, todo = {start}, [start]
        while todo:
            x = todo.pop()
            if x[0] == "NONE" and x != start:
                continue
            for y in _EDGES.get(x, []):
                if y not in seen:
                    seen.add(y)
                    todo.append(y)
        for y in seen:
            out.add(((int(Mode[start[0]]), int(_OUT[start[1]])), (int(Mode[y[0]]), int(_OUT[y[1]]))))
    return frozenset(out)


LEGAL = legal_pairs()


def slot_mode(s: State, agent: int, slot: int) -> tuple[int, int]:
    ag = s.agents[agent]
    if ag.goal is not None and ag.goal.slot == slot:
        return int(ag.goal.mode), int(ag.goal.outcome)
    if slot in ag.candidates:
        return int(Mode.FORMULATED), int(Outcome.UNKNOWN)
    return int(Mode.NONE), int(Outcome.UNKNOWN)


def lifecycle_concrete(scn: Scenario, s: State, st: Step, s2: State) -> str | None:
    """lifecycle_legal: every goal's (mode, outcome) changes only along the CX's transitions."""
    for a in range(len(s.agents)):
        before, after = s.agents[a], s2.agents[a]
        if before is after:
            continue
        # Every other slot is NONE on both sides (slot_mode).
        moved = {g.slot for g in (before.goal, after.goal) if g is not None}
        moved |= before.candidates | after.candidates
        for sl in (x for x in scn.agent_slots[a] if x in moved):
            x, y = slot_mode(s, a, sl), slot_mode(s2, a, sl)
            if x != y and (x, y) not in LEGAL:
                return (f"{scn.slots[sl].name}@{scn.agents[a]}: {Mode(x[0]).name}({Outcome(x[1]).name}) → "
                        f"{Mode(y[0]).name}({Outcome(y[1]).name}) is not a CX transition")
    return None


def _zmode(enc: Encoding, v, a: int, sl: int) -> tuple[z3.BitVecRef, z3.BitVecRef]:
    here = z3.And(v.has_goal[a], v.gslot[a] == sl)
    m = z3.If(here, v.gmode[a], z3.If(v.cand[a][sl], enc.small(int(Mode.FORMULATED), v.gmode[a]),
                                      enc.small(int(Mode.NONE), v.gmode[a])))
    o = z3.If(here, v.gout[a], enc.small(int(Outcome.UNKNOWN), v.gout[a]))
    return m, o


def lifecycle_symbolic(enc: Encoding, i: int) -> z3.BoolRef:
    """Some slot's (mode, outcome) pair before and after, packed as one code
    (mode, outcome, mode′, outcome′ side by side), is no LEGAL code."""
    v, w = enc.sv(i), enc.sv(i + 1)
    mb, ob = enc.w.mode, enc.w.outcome

    def code(x: tuple[int, int], y: tuple[int, int]) -> int:
        return (((x[0] << ob | x[1]) << mb | y[0]) << ob) | y[1]
    legal = sorted({code(x, y) for x, y in LEGAL})
    bad = []
    for a in range(enc.n):
        for sl in enc.scn.agent_slots[a]:
            (m, o), (m2, o2) = _zmode(enc, v, a, sl), _zmode(enc, w, a, sl)
            code = z3.Concat(m, o, m2, o2)
            bad.append(z3.Not(_or(code == c for c in legal)))
    return _or(bad)


# ============================================================================ promise scopes
Scope = tuple[str, int | None] | None
"""Which promises a promise claim judges: (goal class or family, template index or None for
all of them); None judges every promise."""


def _in_scope(scn: Scenario, scope: Scope, slot: int, template: int) -> bool:
    if scope is None:
        return True
    key, index = scope
    sl = scn.slots[slot]
    return key in (sl.cls, sl.family) and (index is None or template == index)


def _z_in_scope(enc: Encoding, v, b: int, members: tuple[tuple[int, int], ...],
                scope: Scope) -> z3.BoolRef | None:
    """When b's current promise record (standing for `members`, (slot, template) pairs) is one
    the scope judges: None if never, else a term over b's goal slot."""
    if scope is None:
        return z3.BoolVal(True)
    inside = [s for s, k in members if _in_scope(enc.scn, scope, s, k)]
    if not inside:
        return None
    if len(inside) == len(members):
        return z3.BoolVal(True)
    return _or(enc.at_slot(v, b, s) for s in inside)


# ============================================================================ promises_kept
def kept_concrete(scn: Scenario, s: State, st: Step, s2: State, scope: Scope = None) -> str | None:
    """promises_kept: every promise holds by its valid-at V.  When time passes V
    (advance_time from now ≤ V to now′ > V) while the promise exists, its literal is in effect
    in its promiser's view; and a goal that completes at or before V, withdrawing the promise
    (all but cx's do-not-invalidate ones, which live on and are checked at V), leaves it in
    effect.  A goal completing after V is not late if the literal held at V.  The goal of a
    stalled agent never completes, so its promises are not checked here (timeout_soundness and
    deadlock_freedom judge what its silence costs).  `promises_kept[C:i]` judges only promise i
    of goal class (or family) C, `promises_kept[C]` every promise of C (see `claims_of`)."""
    if not scn.options.use_promises:
        return None
    if st.name == "advance_time":
        for p in promises(scn, s):
            if not _in_scope(scn, scope, p.goal.slot, p.template):
                continue
            ag = s.agents[p.goal.agent]
            if ag.phase == Phase.STALLED and p not in ag.orphans:
                continue
            if s.now <= p.valid_at < s2.now and not _in_effect(scn, s, p.goal.agent, p.atom, p.negated):
                return (f"{_promiser(scn, s, p)}: promise {_literal(p.atom, p.negated)}@{p.valid_at} "
                        f"not in effect at its valid-at (time {s.now} → {s2.now})")
    if st.name == "complete_goal":
        a, g = st.agent, s.agents[st.agent].goal
        for p in goal_promises(scn, s, a, g):
            if not _in_scope(scn, scope, g.slot, p.template):
                continue
            survives = p.dni and scn.options.semantics == "cx"
            if not survives and not _in_effect(scn, s, a, p.atom, p.negated):
                return (f"{scn.slots[g.slot].name}@{scn.agents[a]} completed at t={s.now}, withdrawing its "
                        f"promise {_literal(p.atom, p.negated)}@{p.valid_at}, which is not in effect")
    return None


def _in_effect(scn: Scenario, s: State, a: int, atom: tuple, negated: bool) -> bool:
    return (atom in view(scn, s, a)) != negated


def _literal(atom: tuple, negated: bool) -> str:
    return f"{'not ' if negated else ''}({atom[0]} {' '.join(atom[1])})"


def _promiser(scn: Scenario, s: State, p) -> str:
    return f"{scn.slots[p.goal.slot].name}@{scn.agents[p.goal.agent]}"


def kept_symbolic(enc: Encoding, i: int, scope: Scope = None) -> z3.BoolRef:
    if not enc.scn.options.use_promises:
        return z3.BoolVal(False)
    v, w, sel = enc.sv(i), enc.sv(i + 1), enc.sel(i)
    advance = enc.picked(sel, "advance_time", None)
    bad = []
    for b in range(enc.n):
        live = v.phase[b] != int(Phase.STALLED)
        done = enc.picked(sel, "complete_goal", b)
        for p in enc.current_promises(v, b):
            here = _z_in_scope(enc, v, b, p.members, scope)
            if here is None:
                continue
            broken = z3.Not(enc.literal(v, b, p.atom, p.negated))
            bad.append(z3.And(advance, live, here, p.present, z3.ULE(v.now, p.valid), z3.ULT(p.valid, w.now),
                              broken))
            withdrawn = z3.Not(p.dni) if enc.survives_goal(True) else z3.BoolVal(True)
            bad.append(z3.And(done, here, p.present, withdrawn, broken))
        for p in enc.orphan_promises(v, b):
            if not _in_scope(enc.scn, scope, *p.members[0]):
                continue
            broken = z3.Not(enc.literal(v, b, p.atom, p.negated))
            bad.append(z3.And(advance, p.present, z3.ULE(v.now, p.valid), z3.ULT(p.valid, w.now), broken))
    return _or(bad)


# ============================================================================ promises_achieved
def achieved_concrete(scn: Scenario, s: State, st: Step, s2: State, scope: Scope = None) -> str | None:
    """promises_achieved: every promise is achieved — its literal was in effect in its
    promiser's view at some time after the promise was made (the anchor: formulation under
    cx, dispatch under paper) and no later than its valid-at V.  Judged where promises_kept
    judges: when time passes V while the promise exists (the step's own interval counts),
    and when its goal completes and withdraws it.  Goal.achieved (executive.note_achieved)
    holds the history.  Not judged: the promises of a stalled agent (as promises_kept) and
    do-not-invalidate orphans, whose history ends with their goal.  Neither reading implies
    the other: a promise whose literal holds at V only because it held when it was made (V =
    made) is kept, not achieved; one achieved early and undone before V is achieved, not kept.
    Scoped like promises_kept: `promises_achieved[C:i]`, `promises_achieved[C]`."""
    if not scn.options.use_promises or st.name not in ("advance_time", "complete_goal"):
        return None
    for a, ag in enumerate(s.agents):
        g, g2 = ag.goal, s2.agents[a].goal
        if g is None or ag.phase == Phase.STALLED or (st.name == "complete_goal" and st.agent != a):
            continue
        for p in goal_promises(scn, s, a, g):
            if p.template in g2.achieved or not _in_scope(scn, scope, g.slot, p.template):
                continue
            if st.name == "advance_time" and s.now <= p.valid_at < s2.now:
                return (f"{_promiser(scn, s, p)}: promise {_literal(p.atom, p.negated)}@{p.valid_at} "
                        f"never in effect after it was made (time {s.now} → {s2.now})")
            if st.name == "complete_goal" and not (p.dni and scn.options.semantics == "cx"):
                return (f"{scn.slots[g.slot].name}@{scn.agents[a]} completed at t={s.now}, withdrawing "
                        f"its promise {_literal(p.atom, p.negated)}@{p.valid_at}, never achieved")
    return None


def achieved_symbolic(enc: Encoding, i: int, scope: Scope = None) -> z3.BoolRef:
    if not enc.scn.options.use_promises:
        return z3.BoolVal(False)
    v, w, sel = enc.sv(i), enc.sv(i + 1), enc.sel(i)
    advance = enc.picked(sel, "advance_time", None)
    bad = []
    for b in range(enc.n):
        live = v.phase[b] != int(Phase.STALLED)
        done = enc.picked(sel, "complete_goal", b)
        for (sl, k), ach in w.ach[b].items():
            if not _in_scope(enc.scn, scope, sl, k):
                continue
            t = enc.scn.slots[sl].promises[k]
            valid = enc.anchor(v, b) + enc.time(t.offset)
            exists = z3.And(enc.promising(v, b), v.gslot[b] == sl, enc.stands(v, b, valid))
            missed = z3.And(exists, z3.Not(ach))
            bad.append(z3.And(advance, live, missed, z3.ULE(v.now, valid), z3.ULT(valid, w.now)))
            if not enc.survives_goal(t.dni):
                bad.append(z3.And(done, missed))
    return _or(bad)


# ============================================================================ registry
def _state_claim(name, conc, sym) -> Claim:
    return Claim(name, "state", conc.__doc__ or "", conc, sym)


CLAIMS: dict[str, list[Claim]] = {
    "deadlock_freedom": [_state_claim("deadlock_freedom", deadlock_concrete, deadlock_symbolic)],
    "promise_graph_acyclic": [_state_claim("promise_graph_acyclic", acyclic_concrete, acyclic_symbolic)],
    "timeout_soundness": [_state_claim("timeout_soundness", timeout_state_concrete, timeout_state_symbolic),
                          Claim("timeout_soundness", "step", timeout_step_concrete.__doc__ or "",
                                timeout_step_concrete, timeout_step_symbolic)],
    "resources_held_exclusively": [_state_claim("resources_held_exclusively", exclusive_concrete,
                                                exclusive_symbolic)],
    "lifecycle_legal": [Claim("lifecycle_legal", "step", lifecycle_concrete.__doc__ or "",
                              lifecycle_concrete, lifecycle_symbolic)],
    "promises_kept": [Claim("promises_kept", "step", kept_concrete.__doc__ or "", kept_concrete,
                            kept_symbolic)],
    "promises_achieved": [Claim("promises_achieved", "step", achieved_concrete.__doc__ or "",
                                achieved_concrete, achieved_symbolic)],
}
PROPERTIES: tuple[str, ...] = tuple(CLAIMS)

SCOPED_BASES: tuple[str, ...] = ("promises_kept", "promises_achieved")
_SCOPED = re.compile(r"^(" + "|".join(SCOPED_BASES) + r")\[([^\]\[:\s]+)(?::([0-9]+))?\]$")
_SCOPED_CLAIMS: dict[str, list[Claim]] = {}


def scope_of(name: str) -> tuple[str, str, int | None] | None:
    """(base property, class or family, template index or None) of a scoped name such as
    `promises_kept[DELIVER:1]` or `promises_achieved[START-MACHINE]`; None for any other name."""
    m = _SCOPED.match(name)
    if m is None:
        return None
    return m.group(1), m.group(2), None if m.group(3) is None else int(m.group(3))


def is_property(name: str) -> bool:
    """A safety property's name: one of PROPERTIES or a scoped promise claim (by its form; which
    classes exist is the scenario's: `scope_error`)."""
    return name in CLAIMS or scope_of(name) is not None


def needs_monitors(names) -> bool:
    """Whether checking these properties needs the encoding's `ach` history variables: only
    promises_achieved (whole or scoped) reads them (achieved_symbolic); for the others they
    are outside the cone of influence (encodings/transition.py `Encoding.monitors`)."""
    return any(n == "promises_achieved" or (scope_of(n) or ("",))[0] == "promises_achieved"
               for n in names)


def claims_of(name: str) -> list[Claim]:
    """The claims of a safety property; a scoped name gets its base's claims restricted to the
    promises of its class (or family) and template."""
    if name in CLAIMS:
        return CLAIMS[name]
    if name not in _SCOPED_CLAIMS:
        sc = scope_of(name)
        if sc is None:
            raise KeyError(name)
        base, key, index = sc
        conc, sym = ((kept_concrete, kept_symbolic) if base == "promises_kept"
                     else (achieved_concrete, achieved_symbolic))
        which = f"promise {index}" if index is not None else "every promise"
        doc = f"{name}: {base} for {which} of goal class or family {key} only."
        scope = (key, index)
        _SCOPED_CLAIMS[name] = [Claim(name, "step", doc,
                                      lambda scn, s, st, s2: conc(scn, s, st, s2, scope),
                                      lambda enc, i: sym(enc, i, scope))]
    return _SCOPED_CLAIMS[name]


def scope_error(name: str, scn: Scenario) -> str | None:
    """Why a scoped name does not fit the scenario (no goal of that class or family, or no such
    promise), listing what exists; None when it fits or is not scoped."""
    sc = scope_of(name)
    if sc is None:
        return None
    base, key, index = sc
    slots = [sl for sl in scn.slots if key in (sl.cls, sl.family)]
    counts: dict[str, int] = {}
    for sl in scn.slots:
        if sl.promises:
            counts.setdefault(sl.family, len(sl.promises))
            counts.setdefault(sl.cls, len(sl.promises))
    choices = ", ".join(f"{base}[{c}:{'0' if n == 1 else f'0..{n - 1}'}]" for c, n in counts.items()) \
        or "none (no goal promises)"
    if not slots:
        return f"'{name}': no goal of class or family '{key}' in {scn.name}; expected one of {choices}"
    if index is not None and all(index >= len(sl.promises) for sl in slots):
        return (f"'{name}': {key} has {max(len(sl.promises) for sl in slots)} promise(s), numbered from "
                f"0; expected one of {choices}")
    return None


def check_run(scn: Scenario, states: list[State], steps: list[Step],
              names: tuple[str, ...] = PROPERTIES) -> dict[str, tuple[int, str] | None]:
    """Evaluate the concrete checks on a path; per property the first (index, message): the
    index of a state for a state claim, of a step for a step claim; at equal index, the claim
    CLAIMS lists first."""
    out: dict[str, tuple[int, str] | None] = {n: None for n in names}
    for name in names:
        hits = ((i, violation_at(scn, name, kind, states, steps, i))
                for i in range(len(states)) for kind in claim_kinds(name))
        out[name] = next(((i, msg) for i, msg in hits if msg), None)
    return out


__all__ = ["CLAIMS", "PROPERTIES", "SCOPED_BASES", "Claim", "claims_of", "is_property", "scope_of",
           "needs_monitors", "scope_error", "check_run", "wait_for_graph", "legal_pairs", "LEGAL"]


def violation_at(scn: Scenario, name: str, kind: str, states: list[State], steps: list[Step],
                 i: int) -> str | None:
    """The first concrete message of property `name`'s `kind` claims at position i of a path:
    on state i ("state"), or on step i from state i to state i + 1 ("step"); None when none
    fires or the path has no such position.  Every engine, replay and finding asks this."""
    for claim in claims_of(name):
        if claim.kind != kind:
            continue
        if kind == "state" and 0 <= i < len(states):
            msg = claim.concrete(scn, states[i])
        elif kind == "step" and 0 <= i < len(steps) and i + 1 < len(states):
            msg = claim.concrete(scn, states[i], steps[i], states[i + 1])
        else:
            msg = None
        if msg:
            return msg
    return None


def claim_kinds(name: str) -> tuple[str, ...]:
    """The kinds of property `name`'s claims ("state", "step"), in the order CLAIMS lists them."""
    return tuple(dict.fromkeys(c.kind for c in claims_of(name)))


__all__ += ["violation_at", "claim_kinds"]
