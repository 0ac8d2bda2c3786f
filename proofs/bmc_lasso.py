"""Liveness by bounded model checking for lassos: the symbolic form of properties/liveness.py.

At depth k the query asks for a path s0 … sk of the encoding and a loop index l (0 ≤ l < k)
such that sk equals sl in abstract time (model/abstraction.py: times relative to now, capped at
`time_cap`; a goal reference reduced to "is it still its agent's current goal"), some wait of
the claim goes on in every state of sl … sk, no edge of the cycle ends it, and the cycle is
fair: every agent that has a step other than stall_agent enabled in every state of the cycle
takes a step on it, and time advances on it if it can advance in all of it.  A state from
which no step at all is possible, with a wait going on, is a lasso of no steps (l = k).

The symbolic conditions only steer the search: every model is decoded, replayed on the
executive, and judged by `proofs.lasso.lasso_violation`, the same check `replay` applies to
an ITF lasso.  A model that does not pass it is reported as unknown with the reason, never as
a violation.  Depth k bounds the whole lasso (prefix and cycle), so "no counterexample up to
depth k" says only that no lasso of at most k steps exists; the explicit engine
(proofs/lasso.py) explores the whole abstract graph where it fits.
"""
from __future__ import annotations

import ctypes
import time
from typing import Callable

import z3

from promisecheck.encodings.layout import StateVars, decode_state, model_values
from promisecheck.encodings.transition import Encoding
from promisecheck.model.abstraction import time_cap
from promisecheck.model.errors import PromisecheckError
from promisecheck.model.scenario import Scenario
from promisecheck.model.state import Mode, Outcome, Phase
from promisecheck.model.steps import BY_NAME, STEPS
from promisecheck.proofs.bmc import BudgetExhausted, build_watch
from promisecheck.proofs.lasso import lasso_violation
from promisecheck.proofs.replay import replay_steps
from promisecheck.proofs.verdict import (
    INTERRUPT_REASONS,
    INTERRUPTED,
    Counterexample,
    Progress,
    Status,
    Verdict,
    interrupt_in_ctypes,
)
from promisecheck.properties.liveness import LIVENESS

TIME_VARS = ("cycle_start", "burst_at", "gfat", "gdat", "gpfrom", "ends_at", "waiting",
             "orph_valid", "asked")
"""Base-name prefixes of the state variables that hold times (compared relative to now).  A
variable named by neither list is compared exactly: a lasso through it is then missed, never
wrongly reported (every lasso is replayed).  tests/test_bmc_lasso.py checks every time
variable of the layout is listed."""
GOAL_VARS = ("gslot", "gmode", "gout", "gfat", "gdat", "gpb", "gpfrom", "variant", "pos",
             "running", "ends_at", "waiting", "lrej", "asked")
"""Variables that mean something only while the agent has a goal."""


def _index(name: str, prefix: str) -> int:
    return int(name[len(prefix):].split("_")[0])


class Lassos:
    """The lasso conditions over one encoding's states and selectors."""

    def __init__(self, enc: Encoding) -> None:
        self.enc, self.scn = enc, enc.scn
        self.cap = time_cap(enc.scn)
        self.n = len(enc.scn.agents)
        self.agent_kinds = [k for k in STEPS if k.scope == "agent" and k.name != "stall_agent"]
        self._enabled: dict[tuple[int, int], z3.BoolRef] = {}

    # ------------------------------------------------------------------ abstract equality
    def rel(self, v: StateVars, t: z3.BitVecRef) -> z3.BitVecRef:
        """t - now, capped at ±cap, as a signed value two bits wider; "no time" is cap + 1."""
        w = t.size() + 2
        d = z3.ZeroExt(2, t) - z3.ZeroExt(2, v.now)
        lo, hi = z3.BitVecVal(-self.cap, w), z3.BitVecVal(self.cap, w)
        capped = z3.If(d < lo, lo, z3.If(d > hi, hi, d))
        return z3.If(t == self.enc.none_time(), z3.BitVecVal(self.cap + 1, w), capped)

    def current(self, v: StateVars, c: int, slot: z3.ExprRef, fat: z3.ExprRef) -> z3.BoolRef:
        """The goal reference (c, slot, fat) names agent c's current goal."""
        return z3.And(v.has_goal[c], v.gslot[c] == slot, v.gfat[c] == fat)

    def abstract_equal(self, v: StateVars, u: StateVars) -> z3.BoolRef:
        """v and u are equal in abstract time (model/abstraction.abstract_state)."""
        vv, uu = v.all_vars(), u.all_vars()
        out = []
        for name, x in vv.items():
            y = uu[name]
            if name == "now" or name.startswith(("from_slot", "from_fat", "orph_fat")):
                continue                       # now drops out; references are compared below
            if name.startswith(TIME_VARS):
                same = self.rel(v, x) == self.rel(u, y)
            else:
                same = x == y
            if name.startswith(GOAL_VARS):
                a = _index(name, next(p for p in GOAL_VARS if name.startswith(p)))
                same = z3.Or(z3.Not(v.has_goal[a]), same)
            if name.startswith("orph_valid"):
                a = _index(name, "orph_valid")
                flag = next(f for f, val, _ in v.orphan[a].values() if val.eq(x))
                same = z3.Or(z3.Not(flag), same)
            out.append(same)
        for a in range(self.n):
            for c in range(self.n):
                out.append(z3.Implies(
                    z3.And(v.has_goal[a], v.from_cur[a][c]),
                    z3.And(v.from_slot[a][c] == u.from_slot[a][c],
                           self.current(v, c, v.from_slot[a][c], v.from_fat[a][c])
                           == self.current(u, c, u.from_slot[a][c], u.from_fat[a][c]))))
            for key, (flag, _valid, fat) in v.orphan[a].items():
                ufat = u.orphan[a][key][2]
                out.append(z3.Implies(flag, self.current(v, a, key[0], fat)
                                      == self.current(u, a, key[0], ufat)))
        return z3.And(out)

    # ------------------------------------------------------------------ enabledness
    def enabled(self, i: int, b: int) -> z3.BoolRef:
        """Agent b has a step other than stall_agent enabled in state i."""
        if (i, b) not in self._enabled:
            v = self.enc.sv(i)
            self._enabled[(i, b)] = z3.Or([self.enc.any_enabled(v, k, b) for k in self.agent_kinds])
        return self._enabled[(i, b)]

    def nothing_enabled(self, i: int) -> z3.BoolRef:
        v = self.enc.sv(i)
        terms = [self.enc.any_enabled(v, k, a) for k in STEPS
                 for a in ([None] if k.scope == "global" else range(self.n))]
        return z3.Not(z3.Or(terms))

    def is_kind(self, i: int, name: str) -> z3.BoolRef:
        return self.enc.sel(i).kind == STEPS.index(BY_NAME[name])

    def moves(self, i: int, b: int) -> z3.BoolRef:
        sel = self.enc.sel(i)
        kinds = [STEPS.index(k) for k in self.agent_kinds]
        return z3.And(sel.who == b, z3.Or([sel.kind == x for x in kinds]))

    def fair(self, lo: int, k: int) -> z3.BoolRef:
        """The cycle of transitions lo … k-1 (states lo … k-1; state k equals lo) is fair."""
        cyc = range(lo, k)
        out = [z3.Or([self.moves(j, b) for j in cyc] + [z3.Not(self.enabled(j, b)) for j in cyc])
               for b in range(self.n)]
        out.append(z3.Or([self.is_kind(j, "advance_time") for j in cyc]
                         + [z3.Not(self.enc.guard_advance_time(self.enc.sv(j))) for j in cyc]))
        return z3.And(out)

    # ------------------------------------------------------------------ waits
    def _dispatched(self, v: StateVars, a: int) -> z3.BoolRef:
        return z3.And(v.has_goal[a], v.gmode[a] == int(Mode.DISPATCHED),
                      v.phase[a] != int(Phase.STALLED))

    def _finished(self, v: StateVars, a: int) -> z3.BoolRef:
        return z3.And(v.has_goal[a], v.gmode[a] == int(Mode.FINISHED),
                      z3.Or(v.gout[a] == int(Outcome.COMPLETED), v.gout[a] == int(Outcome.FAILED)))

    def waits(self, name: str, lo: int, k: int) -> z3.BoolRef:
        """Some wait of claim `name` goes on in states lo … k and no edge among them ends it."""
        enc = self.enc
        states = [enc.sv(j) for j in range(lo, k + 1)]
        first = states[0]
        if name in ("goals_finish", "waits_end"):
            per_agent = []
            for a in range(self.n):
                same = [z3.And(self._dispatched(v, a), v.gslot[a] == first.gslot[a],
                               v.gfat[a] == first.gfat[a]) for v in states]
                if name == "waits_end":
                    same += [z3.And(z3.Not(v.running[a]), z3.ULT(v.pos[a], enc.plan_len(v, a)),
                                    v.pos[a] == first.pos[a]) for v in states]
                per_agent.append(z3.And(same))
            return z3.Or(per_agent)
        if name == "no_livelock":
            out = [z3.Not(v.ended) for v in states]
            for v, w in zip(states, states[1:]):
                for a in range(self.n):
                    new = z3.And(self._finished(w, a),
                                 z3.Not(z3.And(self._finished(v, a), v.gslot[a] == w.gslot[a])))
                    out.append(z3.Not(new))
            busy = LIVENESS[name].busy    # the cycle keeps trying (a stutter does not)
            out.append(z3.Or([self.is_kind(j, s) for j in range(lo, k) for s in sorted(busy)]))
            return z3.And(out)
        raise PromisecheckError(f"no symbolic lasso condition for {name!r}")

    def lasso(self, name: str, k: int) -> tuple[z3.BoolRef, list[z3.BoolRef]]:
        """Some lasso of `name` closes at state k; the per-loop-index literals say which."""
        loops = []
        for lo in range(k):
            loops.append(z3.And(self.abstract_equal(self.enc.sv(lo), self.enc.sv(k)),
                                self.waits(name, lo, k), self.fair(lo, k)))
        loops.append(z3.And(self.nothing_enabled(k), z3.Not(self.enc.sv(k).ended),
                            self.waits(name, k, k)))
        return z3.Or(loops), loops


def check_liveness_bmc(scn: Scenario, properties: tuple[str, ...], depth: int,
                       budget: float | None = None,
                       progress: Callable[[Progress], None] | None = None) -> dict[str, Verdict]:
    """Per liveness property: violated (a replayed lasso of at most `depth` steps), no
    counterexample up to `depth`, or unknown (budget, interrupt, a rejected lasso)."""
    t0 = time.monotonic()
    open_ = list(properties)
    out: dict[str, Verdict] = {}

    def close_open(status, reached: int, reason: str = "") -> dict[str, Verdict]:
        for p in open_:
            out[p] = Verdict(p, status, max(0, reached), reason, seconds=time.monotonic() - t0)
        return out

    reached = -1
    try:
        enc = Encoding.for_depth(scn, depth, on_build=build_watch(budget, progress))
        lassos = Lassos(enc)
        solver = z3.SolverFor("QF_BV")
        solver.add(enc.init(enc.sv(0)))
        for k in range(depth + 1):
            if k > 0:
                solver.add(enc.transition(k - 1))
            for name in list(open_):
                left = None if budget is None else budget - (time.monotonic() - t0)
                if left is not None and left <= 0:
                    return close_open(Status.UNKNOWN, reached, f"time budget of {budget:g} s ran out")
                if left is not None:
                    solver.set("timeout", max(1, int(left * 1000)))
                bad, loops = lassos.lasso(name, k)
                lit = z3.Bool(f"lasso_{name}@{k}")
                solver.add(z3.Implies(lit, bad))
                res = solver.check(lit)
                if res == z3.unknown:
                    reason = solver.reason_unknown()
                    if reason in INTERRUPT_REASONS and (budget is None or left > 0.05):
                        return close_open(Status.UNKNOWN, reached, INTERRUPTED)
                    out[name] = Verdict(name, Status.UNKNOWN, max(0, k - 1),
                                        f"time budget of {budget:g} s ran out" if budget
                                        else f"z3: {reason}", seconds=time.monotonic() - t0)
                    open_.remove(name)
                elif res == z3.sat:
                    out[name] = _decoded(enc, scn, name, solver.model(), k, loops, t0)
                    open_.remove(name)
            reached = k
            if progress:
                progress(Progress(k, time.monotonic() - t0, list(open_)))
            if not open_:
                break
    except KeyboardInterrupt:
        return close_open(Status.UNKNOWN, reached, INTERRUPTED)
    except ctypes.ArgumentError as exc:   # a Ctrl-C inside a z3 call's argument conversion
        if not interrupt_in_ctypes(exc):
            raise
        return close_open(Status.UNKNOWN, reached, INTERRUPTED)
    except BudgetExhausted as exc:
        return close_open(Status.UNKNOWN, reached, str(exc))
    return close_open(Status.HOLDS_TO_DEPTH, depth)


def _decoded(enc: Encoding, scn: Scenario, name: str, model: z3.ModelRef, k: int,
             loops: list[z3.BoolRef], t0: float) -> Verdict:
    """The model as a lasso, replayed on the executive and judged by lasso_violation."""
    seconds = time.monotonic() - t0
    loop = next((lo for lo, c in enumerate(loops) if z3.is_true(model.eval(c, True))), None)
    try:
        steps = [enc.decode_step(model, t) for t in range(k)]
        states = [decode_state(enc.lay, model_values(enc.sv(t), model)) for t in range(k + 1)]
    except (PromisecheckError, ValueError, KeyError, IndexError) as exc:
        return Verdict(name, Status.UNKNOWN, max(0, k - 1), f"lasso rejected: the model does not decode "
                       f"({exc})", seconds=seconds)
    run = replay_steps(scn, steps)
    if run.mismatch or run.states != states:
        why = run.mismatch or "the replayed states differ from the decoded ones"
        return Verdict(name, Status.UNKNOWN, max(0, k - 1), f"lasso rejected: {why}", seconds=seconds)
    msg, why = lasso_violation(scn, name, run.states, run.steps, loop)
    if msg is None:
        return Verdict(name, Status.UNKNOWN, max(0, k - 1), f"lasso rejected: {why}", seconds=seconds)
    text = f"{msg} (lasso: the last state returns to state {loop})"
    return Verdict(name, Status.VIOLATED, k, text, Counterexample(name, run.steps, run.states, text, loop),
                   seconds=seconds)


__all__ = ["check_liveness_bmc", "Lassos", "TIME_VARS", "GOAL_VARS"]
