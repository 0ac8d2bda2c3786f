"""Lemmas that strengthen the unbounded engines, each proved inductive before it is used.

Candidates are facts we expect of every reachable encoded state: the encoding's *type
invariant* (every field in its range, and a goal's fields consistent with its mode: no goal
means canonical zeros, a running action means DISPATCHED, a committed or dispatched goal's
outcome is UNKNOWN) and the *lock table* (an owner holds what it owns, and owns what it holds:
owner[r] = a ⇔ acq[a][r]).  `houdini` keeps the largest subset that holds initially and is
inductive relative to itself (Houdini's algorithm: drop every candidate that fails, repeat),
so a planted bug that breaks a candidate simply loses that lemma; nothing unproved is used.

`goal_history` and `wait_order` are the candidates behind promise_graph_acyclic (the paper's
lemma and its resource half, docs/results.md "Proofs for every depth"): a live
formulated-from edge points to a goal that was dispatched, a stale one (its promiser's goal
is gone) names a formulation second already past or a slot its burst no longer offers, so a
goal is never born with an edge into it; and under atomic locks a goal waits for a resource
only before it holds anything (COMMITTED) or, once DISPATCHED, for a delayed resource whose
PROMISE-r twin it holds, which no other goal can then hold.  Every edge-creating step then
adds edges out of a goal no non-trivial edge enters, so no cycle can close.  The timing
candidates need the encoding's exact range: they hold on `HorizonSystem`
(proofs/system.py) and are dropped on the unrestricted one, where times wrap.
"""
from __future__ import annotations

import time
from typing import Callable

import z3

from promisecheck.encodings.formula_z3 import z3_all as _and
from promisecheck.encodings.formula_z3 import z3_any as _or
from promisecheck.encodings.transition import Encoding
from promisecheck.model.scenario import promise_token
from promisecheck.model.state import Mode, Outcome, Phase
from promisecheck.proofs.certificate import UnboundedSystem, shift

Lemma = tuple[str, z3.BoolRef]


def type_invariant(enc: Encoding) -> list[Lemma]:
    """Range and mode-consistency candidates over state 0, one per agent and fact."""
    v, n = enc.sv(0), enc.n
    out: list[Lemma] = []
    live_modes = (Mode.COMMITTED, Mode.DISPATCHED, Mode.FINISHED)
    if enc.scn.options.latency > 0:
        live_modes += (Mode.SELECTED,)   # waiting for its plan (expand_goal)
    for a, who in enumerate(enc.scn.agents):
        out.append((f"phase of {who} is a phase", z3.ULE(v.phase[a], max(Phase))))
        out.append((f"{who}'s goal has a live mode",
                    z3.Implies(v.has_goal[a], _or(v.gmode[a] == int(m) for m in live_modes))))
        zero = [v.gslot[a] == 0, v.gmode[a] == 0, v.gout[a] == 0, v.pos[a] == 0,
                z3.Not(v.running[a]), z3.Not(v.gpb[a])]
        zero += [z3.Not(x) for x in v.req[a].values()] + [z3.Not(x) for x in v.acq[a].values()]
        out.append((f"no goal of {who} means canonical zeros", z3.Implies(z3.Not(v.has_goal[a]), _and(zero))))
        out.append((f"{who} runs an action only while DISPATCHED",
                    z3.Implies(v.running[a], z3.And(v.has_goal[a], v.gmode[a] == int(Mode.DISPATCHED)))))
        undecided = z3.Or(v.gmode[a] == int(Mode.COMMITTED), v.gmode[a] == int(Mode.DISPATCHED))
        out.append((f"{who}'s undecided goal has outcome UNKNOWN",
                    z3.Implies(z3.And(v.has_goal[a], undecided), v.gout[a] == int(Outcome.UNKNOWN))))
        idle = z3.Or([v.phase[a] == int(ph) for ph in (Phase.FORMULATING, Phase.RETRYING, Phase.CYCLE_WAIT)])
        out.append((f"{who} has no goal while formulating, retrying or waiting",
                    z3.Implies(idle, z3.Not(v.has_goal[a]))))
        out.append((f"{who} has a goal while ACTIVE",
                    z3.Implies(v.phase[a] == int(Phase.ACTIVE), v.has_goal[a])))
        out.append((f"{who} has no goal once the mission ended", z3.Implies(v.ended, z3.Not(v.has_goal[a]))))
        out.append((f"{who}'s acquired resources are required",
                    _and(z3.Implies(v.acq[a][r], v.req[a][r]) for r in v.acq[a])))
        out.append((f"{who}'s goal is at one of its slots",
                    z3.Implies(v.has_goal[a], _or(v.gslot[a] == s for s in enc.scn.agent_slots[a]))))
    for r, owner in v.owner.items():
        out.append((f"owner of {r} is an agent or none", z3.ULE(owner, n)))
    return out


def lock_table(enc: Encoding) -> list[Lemma]:
    """owner[r] = a exactly when a's goal has acquired r."""
    v = enc.sv(0)
    out: list[Lemma] = []
    for r, owner in v.owner.items():
        for a, who in enumerate(enc.scn.agents):
            out.append((f"{who} owns {r} iff its goal acquired it",
                        (owner == a) == z3.And(v.has_goal[a], v.acq[a][r])))
    return out


def goal_modes(enc: Encoding) -> list[Lemma]:
    """A goal's mode against its outcome, plan position and siblings (lifecycle_legal)."""
    v, scn = enc.sv(0), enc.scn
    none = enc.none_time()
    out: list[Lemma] = []
    for a, who in enumerate(scn.agents):
        g = v.has_goal[a]
        mode = lambda m, a=a: v.gmode[a] == int(m)  # noqa: E731
        out.append((f"{who}'s committed goal is not dispatched yet",
                    z3.Implies(z3.And(g, mode(Mode.COMMITTED)),
                               z3.And(v.gdat[a] == none, v.pos[a] == 0, z3.Not(v.running[a])))))
        out.append((f"{who}'s finished goal has an outcome",
                    z3.Implies(z3.And(g, mode(Mode.FINISHED)), v.gout[a] != int(Outcome.UNKNOWN))))
        out.append((f"{who}'s goal is not also a sibling candidate",
                    z3.Implies(g, _and(z3.Implies(v.gslot[a] == s, z3.Not(c))
                                       for s, c in v.cand[a].items()))))
    return out


def goal_history(enc: Encoding) -> list[Lemma]:
    """What a goal's stored times, burst and plan say about its past, and what a
    formulated-from reference (from_cur/from_slot/from_fat) says about its promiser's goal."""
    v, scn = enc.sv(0), enc.scn
    none = enc.none_time()
    out: list[Lemma] = [("now is within the encoding's exact range",
                         z3.ULE(v.now, z3.BitVecVal(enc.w.max_now, v.now.size())))]
    for a, who in enumerate(scn.agents):
        g = v.has_goal[a]
        mode = lambda m, a=a: v.gmode[a] == int(m)  # noqa: E731
        out.append((f"{who}'s goal was formulated no later than now",
                    z3.Implies(g, z3.ULE(v.gfat[a], v.now))))
        out.append((f"{who}'s burst started no later than now",
                    z3.Or(v.burst_at[a] == none, z3.ULE(v.burst_at[a], v.now))))
        out.append((f"{who}'s goal was formulated at its burst",
                    z3.Implies(g, v.gfat[a] == v.burst_at[a])))
        out.append((f"{who} retries only within a burst",
                    z3.Implies(v.phase[a] == int(Phase.RETRYING), v.burst_at[a] != none)))
        out.append((f"{who}'s dispatched goal has a dispatch time",
                    z3.Implies(z3.And(g, mode(Mode.DISPATCHED)), v.gdat[a] != none)))
        out.append((f"{who}'s running action ends after the goal's formulation",
                    z3.Implies(z3.And(g, mode(Mode.DISPATCHED), v.running[a]),
                               z3.ULT(v.gfat[a], v.ends_at[a]))))
        out.append((f"{who}'s goal past its first action was formulated in an earlier second",
                    z3.Implies(z3.And(g, mode(Mode.DISPATCHED), v.pos[a] != 0),
                               z3.ULT(v.gfat[a], v.now))))
        out.append((f"{who}'s goal finished after dispatch was formulated in an earlier second",
                    z3.Implies(z3.And(g, mode(Mode.FINISHED), v.gdat[a] != none),
                               z3.ULT(v.gfat[a], v.now))))
        out.append((f"{who}'s dispatched goal requires its delayed resources",
                    z3.Implies(z3.And(g, mode(Mode.DISPATCHED)),
                               _and(z3.Implies(d, v.req[a][r]) for r, d in v.delayed[a].items()))))
        awaited = [z3.Implies(z3.And(v.req[a][r], z3.Not(v.acq[a][r])),
                              v.delayed[a].get(r, z3.BoolVal(False))) for r in v.req[a]]
        out.append((f"{who}'s dispatched goal waits only for delayed resources",
                    z3.Implies(z3.And(g, mode(Mode.DISPATCHED)), _and(awaited))))
        plans = [z3.And(v.gslot[a] == s, v.variant[a] == vi)
                 for s in scn.agent_slots[a] for vi in range(len(scn.slots[s].plans))]
        out.append((f"{who}'s undecided goal has a plan of its slot",
                    z3.Implies(z3.And(g, z3.Or(mode(Mode.COMMITTED), mode(Mode.DISPATCHED))), _or(plans))))
        out.append((f"{who} has formulated-from references only with a goal",
                    z3.Implies(z3.Not(g), z3.Not(_or(v.from_cur[a])))))
        for b, other in enumerate(scn.agents):
            if b == a:
                continue
            ref, fs, ff = v.from_cur[a][b], v.from_slot[a][b], v.from_fat[a][b]
            match = z3.And(v.has_goal[b], v.gslot[b] == fs, v.gfat[b] == ff)
            promiser = z3.Or(v.gmode[b] == int(Mode.DISPATCHED), v.gmode[b] == int(Mode.FINISHED))
            out.append((f"{who}'s goal was formulated from a dispatched goal of {other}",
                        z3.Implies(z3.And(ref, match), z3.And(promiser, v.gdat[b] != none))))
            out.append((f"{who}'s stale reference to {other} names a past second",
                        z3.Implies(z3.And(ref, z3.Not(match)), z3.ULT(ff, v.now))))
            out.append((f"{who}'s stale reference to {other} names no slot {other}'s burst offers",
                        z3.Implies(z3.And(ref, z3.Not(match), ff == v.burst_at[b]),
                                   _and(z3.Implies(fs == s, z3.Not(c)) for s, c in v.cand[b].items()))))
    return out


def wait_order(enc: Encoding) -> list[Lemma]:
    """Under atomic locks: a committed goal holds nothing or all it requires, and holds the
    PROMISE-r twin of every base resource it holds; a dispatched goal waiting for r holds
    r's twin."""
    v, scn = enc.sv(0), enc.scn
    out: list[Lemma] = []
    twins = [(r, promise_token(r)) for r in enc.lay.base_resources if promise_token(r) in v.acq[0]]
    for a, who in enumerate(scn.agents):
        g = v.has_goal[a]
        committed = z3.And(g, v.gmode[a] == int(Mode.COMMITTED))
        dispatched = z3.And(g, v.gmode[a] == int(Mode.DISPATCHED))
        none_held = z3.Not(_or(v.acq[a].values()))
        all_held = _and(z3.Implies(v.req[a][r], v.acq[a][r]) for r in v.req[a])
        out.append((f"{who} has no lock answer pending",
                    z3.Not(z3.Or(_or(v.pend[a].values()), v.lrej[a]))))
        out.append((f"{who}'s committed goal holds nothing or all it requires",
                    z3.Implies(committed, z3.Or(none_held, all_held))))
        if twins:
            out.append((f"{who}'s committed goal requires the twin of what it requires or awaits",
                        z3.Implies(committed, _and(z3.Implies(z3.Or(v.req[a][r], v.delayed[a][r]),
                                                              v.req[a][t]) for r, t in twins))))
            out.append((f"{who}'s committed goal holds the twin of what it holds",
                        z3.Implies(committed, _and(z3.Implies(v.acq[a][r], v.acq[a][t]) for r, t in twins))))
            out.append((f"{who}'s dispatched goal waiting for r holds r's twin",
                        z3.Implies(dispatched, _and(z3.Implies(z3.And(v.req[a][r], z3.Not(v.acq[a][r])),
                                                               v.acq[a][t]) for r, t in twins))))
    return out


EXTRAS: dict[str, tuple[Callable[[Encoding], list[Lemma]], ...]] = {
    "promise_graph_acyclic": (goal_modes, goal_history, wait_order),
    "lifecycle_legal": (goal_modes,),
}
"""The candidates a property needs beyond the type invariant and the lock table; only the
properties being proved pay for them in Houdini."""


def candidates(enc: Encoding, properties: tuple[str, ...] = ()) -> list[Lemma]:
    """The type invariant and the lock table, and the EXTRAS of `properties`."""
    out = type_invariant(enc) + lock_table(enc)
    for make in dict.fromkeys(f for p in properties for f in EXTRAS.get(p, ())):
        out += make(enc)
    return out


def houdini(system: UnboundedSystem, cands: list[Lemma], timeout_s: float = 60.0,
            deadline: float | None = None) -> list[Lemma]:
    """The largest subset of `cands` that holds initially and is inductive as a whole.

    Batched: one query asks whether some candidate fails (initially, or after a step from
    states where all survivors hold); every candidate the model falsifies is dropped at once,
    until the query is unsat.  A batch the solver cannot decide within `timeout_s` is split
    and its halves asked on their own, until `deadline` (a time.monotonic() value); an
    undecided single candidate, or any undecided batch past the deadline, is dropped
    (nothing unproved is used)."""
    init, t0 = system.init(), system.trans(0)
    kept = _survivors(cands, lambda c: c[1], init, timeout_s, deadline)
    while kept:
        conj = _and(c for _, c in kept)
        nxt = _survivors(kept, lambda c: shift(system, c[1], 0, 1), z3.And(conj, t0), timeout_s,
                         deadline)
        if len(nxt) == len(kept):
            return kept
        kept = nxt
    return kept


def _survivors(cands: list[Lemma], term: Callable[[Lemma], z3.BoolRef], premise: z3.BoolRef,
               timeout_s: float, deadline: float | None = None) -> list[Lemma]:
    """The candidates no model of `premise` falsifies (as `term`), found by repeated batch
    queries (see houdini for what the solver cannot decide)."""
    s = z3.SolverFor("QF_BV")
    s.set("timeout", max(1, int(timeout_s * 1000)))
    s.add(premise)
    return _confirmed(s, list(cands), term, deadline)


def _confirmed(s: z3.Solver, alive: list[Lemma], term: Callable[[Lemma], z3.BoolRef],
               deadline: float | None) -> list[Lemma]:
    """The part of `alive` the solver shows to hold in every model of its assertions."""
    while alive:
        terms = [term(c) for c in alive]
        with s:
            s.add(z3.Not(_and(terms)))
            res = s.check()
            if res == z3.unsat:
                return alive
            if res == z3.sat:
                m = s.model()
                alive = [c for c, x in zip(alive, terms) if z3.is_true(m.eval(x, model_completion=True))]
                continue
        if len(alive) == 1 or (deadline is not None and time.monotonic() >= deadline):
            return []
        half = len(alive) // 2
        return _confirmed(s, alive[:half], term, deadline) + _confirmed(s, alive[half:], term, deadline)
    return alive


__all__ = ["type_invariant", "lock_table", "goal_modes", "goal_history", "wait_order", "EXTRAS",
           "candidates", "houdini",
           "Lemma"]
