"""Engines that prove a property for every depth: k-induction and IC3/PDR (z3's Spacer).

Both are strengthened by lemmas proved inductive first (proofs/lemmas.py), and a "proved"
verdict is returned only with a certificate that z3 and Yices re-checked
(proofs/certificate.py).  A violation is never reported from a prover's word alone: BMC
(proofs/bmc.py) finds the counterexample and the executive replays it.

- `kinduction`: for k = 1, 2, …: the step case (k good steps along a simple path through
  lemma states are followed by a good one) and the base case (no violation within k − 1 steps,
  which is BMC).  Proved at the first k whose step and base are unsat.
- `pdr`: the Horn clauses Inv(x) ← Init(x); Inv(x′) ← Inv(x) ∧ L(x) ∧ T(x, x′);
  Err ← Inv(x) ∧ bad(x) (a step claim: Err ← Inv(x) ∧ T ∧ bad_step), solved by Spacer.  Safe
  gives Spacer's interpretation of Inv; Inv ∧ L is the certificate's invariant.
"""
from __future__ import annotations

import time
from typing import Callable

import z3

from promisecheck.encodings.formula_z3 import z3_all as _and
from promisecheck.model.scenario import Scenario
from promisecheck.proofs.bmc import bmc_system
from promisecheck.proofs.certificate import (
    Certificate,
    UnboundedSystem,
    check_certificate,
    distinct_states,
    shift,
)
from promisecheck.proofs.lemmas import Lemma, candidates, houdini
from promisecheck.proofs.system import HorizonSystem, ScenarioSystem
from promisecheck.proofs.verdict import HOLDS_TO_DEPTH, PROVED, UNKNOWN, Progress, Verdict
from promisecheck.properties.claims import PROPERTIES, needs_monitors

ENGINES = ("kind", "pdr")


class _Clock:
    def __init__(self, budget: float | None) -> None:
        self.start, self.budget = time.monotonic(), budget

    def left(self) -> float | None:
        return None if self.budget is None else max(0.0, self.budget - (time.monotonic() - self.start))

    def out(self) -> bool:
        return self.budget is not None and time.monotonic() - self.start >= self.budget

    def elapsed(self) -> float:
        return time.monotonic() - self.start


def _query(q: z3.BoolRef, clock: _Clock) -> z3.CheckSatResult:
    s = z3.SolverFor("QF_BV")
    left = clock.left()
    if left is not None:
        s.set("timeout", max(1, int(left * 1000)))
    s.add(q)
    return s.check()


def _falsy(x: z3.BoolRef | None) -> z3.BoolRef:
    return z3.BoolVal(False) if x is None else x


def lemma_invariant(system: UnboundedSystem, lemmas: list[Lemma]) -> z3.BoolRef:
    return _and(t for _, t in lemmas)


# ============================================================================ k-induction
def kinduction_system(system: UnboundedSystem, name: str, max_k: int, lemmas: list[Lemma],
                      clock: _Clock) -> Verdict:
    """One property by k-induction up to `max_k` (see the module docstring)."""
    inv = lemma_invariant(system, lemmas)
    for k in range(1, max_k + 1):
        if clock.out():
            return Verdict(name, UNKNOWN, k - 1, f"time budget of {clock.budget:g} s ran out "
                           f"before the {k}-induction step", seconds=clock.elapsed())
        step = _step_query(system, name, k, inv)
        res = _query(step, clock)
        if res == z3.unknown:
            return Verdict(name, UNKNOWN, k - 1, "the solver gave up on the induction step",
                           seconds=clock.elapsed())
        if res == z3.sat:
            continue
        base = bmc_system(system, (name,), k - 1, clock.left())[name]
        if base.status != HOLDS_TO_DEPTH:
            return base
        # k = 1: the step says Inv ∧ P is inductive (P, the state claim, is assumed at state
        # 0), so that is the certificate's invariant; the lemmas alone need not imply P.
        cert_inv = z3.And(inv, z3.Not(_falsy(system.bad(name, "state", 0)))) if k == 1 else inv
        return _certified(system, Certificate(name, cert_inv, "kind", k), clock,
                          f"{k}-induction with {len(lemmas)} lemmas")
    return Verdict(name, UNKNOWN, max_k, f"not {max_k}-inductive (even with {len(lemmas)} "
                   "lemmas); a larger k or a stronger lemma is needed", seconds=clock.elapsed())


def _step_query(system: UnboundedSystem, name: str, k: int, inv: z3.BoolRef) -> z3.BoolRef:
    parts = [shift(system, inv, 0, i) for i in range(k + 1)]
    parts += [system.trans(i) for i in range(k)]
    parts += [z3.Not(_falsy(system.bad(name, "state", i))) for i in range(k)]
    parts += [z3.Not(_falsy(system.bad(name, "step", i))) for i in range(k - 1)]
    parts.append(distinct_states(system, k))
    parts.append(z3.Or(_falsy(system.bad(name, "state", k)), _falsy(system.bad(name, "step", k - 1))))
    return z3.And(parts)


CHECK_MIN_S = 120.0
"""Seconds each solver may take on one condition of a certificate, at least."""


def _certified(system: UnboundedSystem, cert: Certificate, clock: _Clock, how: str) -> Verdict:
    """PROVED only if z3 and Yices both confirm the certificate; else no verdict beyond BMC.
    The re-check gets at least CHECK_MIN_S even when the prover has spent its budget: a proof
    found is worth checking, and a starved check would say unknown (seen under load).  A proof
    over the cone of influence (a system without monitors) is re-checked on the full system:
    its transition only adds constraints, so an invariant inductive without them stays so."""
    left = clock.left()
    full = system.with_monitors() if hasattr(system, "with_monitors") else system
    check_certificate(full, cert, None if left is None else max(left, CHECK_MIN_S))
    if cert.confirmed:
        return Verdict(cert.property, PROVED, cert.k, f"{how}; certificate re-checked by z3 and "
                       "yices", seconds=clock.elapsed(), certificate=cert)
    return Verdict(cert.property, UNKNOWN, 0, f"{how}, but the certificate did not check "
                   f"({cert.summary()})", seconds=clock.elapsed())


# ============================================================================ PDR
def pdr_system(system: UnboundedSystem, name: str, lemmas: list[Lemma], clock: _Clock,
               depth_for_trace: int = 30) -> Verdict:
    """One property by Spacer on the Horn form (see the module docstring)."""
    v0, v1, sel = system.vars_of(0), system.vars_of(1), system.step_vars(0)
    inv_rel = z3.Function(f"Inv_{name}", *[x.sort() for x in v0], z3.BoolSort())
    err = z3.Function(f"Err_{name}", z3.BoolSort())
    fp = z3.Fixedpoint()
    fp.set(engine="spacer")
    left = clock.left()
    if left is not None:
        fp.set("timeout", max(1, int(left * 1000)))
    fp.register_relation(inv_rel, err)
    fp.declare_var(*(v0 + v1 + sel))
    lem = lemma_invariant(system, lemmas)
    fp.rule(inv_rel(*v0), system.init())
    fp.rule(inv_rel(*v1), [inv_rel(*v0), lem, system.trans(0)])
    bad_state, bad_step = system.bad(name, "state", 0), system.bad(name, "step", 0)
    if bad_state is not None:
        fp.rule(err(), [inv_rel(*v0), bad_state])
    if bad_step is not None:
        fp.rule(err(), [inv_rel(*v0), lem, system.trans(0), bad_step])
    try:
        res = fp.query(err())
    except z3.Z3Exception as exc:      # Spacer raises on its timeout or an interrupt
        why = "time budget ran out" if clock.out() or b"canceled" in exc.value else str(exc.value)
        return Verdict(name, UNKNOWN, 0, f"Spacer stopped: {why}", seconds=clock.elapsed())
    if res == z3.unsat:
        delta = fp.get_cover_delta(-1, inv_rel)
        verdict = None
        for order in (list(v0), list(reversed(v0))):   # Spacer's variable numbering
            try:
                body = z3.substitute_vars(delta, *order)
            except z3.Z3Exception:
                continue
            cert = Certificate(name, z3.And(body, lem), "pdr", 1)
            verdict = _certified(system, cert, clock, f"IC3/PDR (Spacer) with {len(lemmas)} lemmas")
            if verdict.status == PROVED:
                return verdict
        return verdict or Verdict(name, UNKNOWN, 0, "Spacer's invariant could not be read back",
                                  seconds=clock.elapsed())
    if res == z3.sat:
        found = bmc_system(system, (name,), depth_for_trace, clock.left())[name]
        if found.status == "violated":
            return found
        return Verdict(name, UNKNOWN, found.depth, "PDR reports a violation, but BMC found no "
                       f"replayed counterexample within depth {depth_for_trace} "
                       f"({found.describe()})", seconds=clock.elapsed())
    return Verdict(name, UNKNOWN, 0, f"Spacer gave up: {fp.reason_unknown()}",
                   seconds=clock.elapsed())


# ============================================================================ entry points
def prove(scn: Scenario, properties: tuple[str, ...] = PROPERTIES, engine: str = "kind",
          max_k: int = 10, budget: float | None = None,
          progress: Callable[[Progress], None] | None = None,
          horizon: bool = False) -> dict[str, Verdict]:
    """Each property by `engine` ("kind" or "pdr"), lemmas proved once per scenario first.
    `horizon`: prove it over `HorizonSystem` (states up to the encoding's exact range, the
    horizon BMC refuses to pass too), which the timing lemmas need; the verdict and the
    certificate say so."""
    monitors = needs_monitors(properties)
    system = HorizonSystem(scn, monitors=monitors) if horizon else ScenarioSystem(scn, monitors=monitors)
    out = prove_system(system, candidates(system.enc, properties), properties, engine, max_k, budget,
                       progress)
    if horizon:
        for v in out.values():
            if v.status == PROVED:
                v.reason += f", for every state up to time {system.horizon} (HorizonSystem)"
                v.certificate.horizon = system.horizon
    return out


def prove_system(system: UnboundedSystem, cands: list[Lemma], properties: tuple[str, ...],
                 engine: str = "kind", max_k: int = 10, budget: float | None = None,
                 progress: Callable[[Progress], None] | None = None) -> dict[str, Verdict]:
    clock = _Clock(budget)
    lemmas = houdini(system, cands, timeout_s=60.0 if budget is None else max(1.0, budget / 4),
                     deadline=None if budget is None else clock.start + budget / 2)
    out: dict[str, Verdict] = {}
    for name in properties:
        if engine == "kind":
            out[name] = kinduction_system(system, name, max_k, lemmas, clock)
        else:
            out[name] = pdr_system(system, name, lemmas, clock)
        if progress:
            progress(Progress(out[name].depth, clock.elapsed(), [p for p in properties if p not in out]))
    return out


__all__ = ["prove", "prove_system", "kinduction_system", "pdr_system", "ENGINES"]
