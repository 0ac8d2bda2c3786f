"""Lemmas that strengthen the unbounded engines, each proved inductive before it is used.

Candidates are facts we expect of every reachable encoded state: the encoding's *type
invariant* (every field in its range, and a goal's fields consistent with its mode: no goal
means canonical zeros, a running action means DISPATCHED, a committed or dispatched goal's
outcome is UNKNOWN) and the *lock table* (an owner holds what it owns, and owns what it holds:
owner[r] = a ⇔ acq[a][r]).  `houdini` keeps the largest subset that holds initially and is
inductive relative to itself (Houdini's algorithm: drop every candidate that fails, repeat),
so a planted bug that breaks a candidate simply loses that lemma; nothing unproved is used.
"""
from __future__ import annotations

from typing import Callable

import z3

from promisecheck.encodings.formula_z3 import z3_all as _and
from promisecheck.encodings.formula_z3 import z3_any as _or
from promisecheck.encodings.transition import Encoding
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


def candidates(enc: Encoding) -> list[Lemma]:
    return type_invariant(enc) + lock_table(enc)


def houdini(system: UnboundedSystem, cands: list[Lemma], timeout_s: float = 60.0) -> list[Lemma]:
    """The largest subset of `cands` that holds initially and is inductive as a whole.

    Batched: one query asks whether some candidate fails (initially, or after a step from
    states where all survivors hold); every candidate the model falsifies is dropped at once,
    until the query is unsat.  An unknown answer keeps no candidate (nothing unproved is used)."""
    init, t0 = system.init(), system.trans(0)
    kept = _survivors(cands, lambda c: c[1], init, timeout_s)
    while kept:
        conj = _and(c for _, c in kept)
        nxt = _survivors(kept, lambda c: shift(system, c[1], 0, 1), z3.And(conj, t0), timeout_s)
        if len(nxt) == len(kept):
            return kept
        kept = nxt
    return kept


def _survivors(cands: list[Lemma], term: Callable[[Lemma], z3.BoolRef], premise: z3.BoolRef,
               timeout_s: float) -> list[Lemma]:
    """The candidates no model of `premise` falsifies (as `term`), found by repeated batch
    queries; [] when the solver cannot decide."""
    s = z3.SolverFor("QF_BV")
    s.set("timeout", max(1, int(timeout_s * 1000)))
    s.add(premise)
    alive = list(cands)
    while alive:
        terms = [term(c) for c in alive]
        with s:
            s.add(z3.Not(_and(terms)))
            res = s.check()
            if res == z3.unsat:
                return alive
            if res == z3.unknown:
                return []
            m = s.model()
            alive = [c for c, x in zip(alive, terms) if z3.is_true(m.eval(x, model_completion=True))]
    return alive


__all__ = ["type_invariant", "lock_table", "candidates", "houdini", "Lemma"]
