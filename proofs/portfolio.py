"""`--engine auto`: BMC and a prover side by side, in separate processes.

Per property the first definitive answer wins: *violated* (BMC's trace, replayed on the
executive in the BMC process) or *proved* (the prover's certificate, re-checked by z3 and
yices in the prover process, and parsed back here).  When neither is definitive, the verdict
is BMC's bounded one ("no counterexample up to depth k") or the better-informed unknown.
The processes are forked, so the scenario is not pickled; verdicts come back over a queue
with certificates as SMT-LIB2 text (z3 terms do not cross processes).
"""
from __future__ import annotations

import multiprocessing as mp
import queue
import time
from dataclasses import replace
from typing import Callable

from promisecheck.model.scenario import Scenario
from promisecheck.proofs.certificate import Certificate, invariant_smt2, read_invariant
from promisecheck.proofs.system import ScenarioSystem
from promisecheck.proofs.verdict import (
    HOLDS_TO_DEPTH,
    INTERRUPTED,
    PROVED,
    UNKNOWN,
    VIOLATED,
    Progress,
    Verdict,
)

GRACE_S = 10.0
"""How long past the budget the portfolio waits for an engine's last answer."""
PROVER_AFTER_BMC_S = 60.0
"""Without a budget: once BMC has answered every property, the prover gets this long, or as
long again as BMC took if that is more, before the open properties keep BMC's verdict.  With
a budget the prover may use all of it."""
PROVER_SHARE_S = 20.0
"""Without a budget: seconds the prover spends on one property before it moves on."""
HARD_TO_PROVE = ("deadlock_freedom", "promises_kept", "promises_achieved")
"""Properties the prover has never proved on the catalogue or Xenonite (docs/results.md): it
tries them last, so that the others get its time first."""


def _bmc_job(scn: Scenario, props: tuple[str, ...], depth: int, budget: float | None,
             out: mp.Queue, solver: str | None = None) -> None:
    from promisecheck.proofs.bmc import SOLVERS, bmc
    for name, v in bmc(scn, props, depth, budget, solver=solver or SOLVERS[0]).items():
        out.put(("bmc", name, v, None))
    out.put(("bmc", None, None, None))


def _prover_job(scn: Scenario, props: tuple[str, ...], engine: str, budget: float | None,
                out: mp.Queue) -> None:
    from promisecheck.proofs.unbounded import prove
    system = ScenarioSystem(scn)
    deadline = None if budget is None else time.monotonic() + budget
    props = tuple(sorted(props, key=lambda n: n in HARD_TO_PROVE))   # stable: easy ones first
    for i, name in enumerate(props):
        share = (PROVER_SHARE_S if deadline is None
                 else max(0.5, (deadline - time.monotonic()) / (len(props) - i)))
        v = prove(scn, (name,), engine, budget=share)[name]
        cert = v.certificate
        text = None if cert is None else (invariant_smt2(system, cert.invariant), cert.k,
                                          cert.engine, dict(cert.checks))
        out.put((engine, name, replace(v, certificate=None), text))
    out.put((engine, None, None, None))


def portfolio(scn: Scenario, props: tuple[str, ...], depth: int, budget: float | None,
              prover: str = "pdr", progress: Callable[[Progress], None] | None = None,
              solver: str | None = None) -> dict[str, Verdict]:
    """Run BMC to `depth` and `prover` on every property at once; see the module docstring."""
    ctx = mp.get_context("fork")
    out: mp.Queue = ctx.Queue()
    jobs = [ctx.Process(target=_bmc_job, args=(scn, props, depth, budget, out, solver),
                        daemon=True),
            ctx.Process(target=_prover_job, args=(scn, props, prover, budget, out), daemon=True)]
    start, done = time.monotonic(), 0
    stop = None if budget is None else start + budget + GRACE_S
    got: dict[str, dict[str, Verdict]] = {n: {} for n in props}
    try:
        for j in jobs:
            j.start()
        if progress:
            progress(Progress(0, time.monotonic() - start, list(props)))
        while done < len(jobs) and not all(_decided(got[n]) for n in props):
            if stop is not None and time.monotonic() > stop:
                break
            try:
                engine, name, v, text = out.get(timeout=1.0)
            except queue.Empty:
                if not any(j.is_alive() for j in jobs):
                    break
                continue
            if name is None:
                done += 1
                if engine == "bmc" and budget is None:   # the prover's grace starts now
                    stop = time.monotonic() + max(PROVER_AFTER_BMC_S, time.monotonic() - start)
                continue
            got[name][engine] = _with_certificate(scn, v, text)
            if progress:
                progress(Progress(v.depth, time.monotonic() - start,
                                  [n for n in props if not _decided(got[n])]))
    except KeyboardInterrupt:   # what was answered stays; the rest is interrupted
        return {n: _best(n, got[n]) if _decided(got[n]) else
                Verdict(n, UNKNOWN, max([v.depth for v in got[n].values()] + [0]), INTERRUPTED)
                for n in props}
    finally:
        for j in jobs:
            if j.pid is not None and j.is_alive():
                j.terminate()
            if j.pid is not None:
                j.join(5)
    return {n: _best(n, got[n]) for n in props}


def _with_certificate(scn: Scenario, v: Verdict, text) -> Verdict:
    """A proved verdict's certificate parsed back; without one it is not proved."""
    if v.status != PROVED:
        return v
    if text is None:
        return replace(v, status=UNKNOWN, reason=f"proved without a certificate: {v.reason}")
    smt2, k, engine, checks = text
    system = ScenarioSystem(scn)
    cert = Certificate(v.property, read_invariant(system, smt2, "prover process"), engine, k, checks)
    return replace(v, certificate=cert) if cert.confirmed else replace(
        v, status=UNKNOWN, reason=f"certificate not confirmed: {cert.summary()}")


def _decided(by_engine: dict[str, Verdict]) -> bool:
    return any(v.status in (PROVED, VIOLATED) for v in by_engine.values())


def _best(name: str, by_engine: dict[str, Verdict]) -> Verdict:
    """Violated or proved first; then BMC's bounded verdict; then any unknown."""
    for status in (VIOLATED, PROVED, HOLDS_TO_DEPTH):
        for v in by_engine.values():
            if v.status == status:
                return v
    reasons = "; ".join(f"{e}: {v.reason}" for e, v in by_engine.items()) or "no engine answered"
    return Verdict(name, UNKNOWN, max([v.depth for v in by_engine.values()] + [-1]), reasons)


__all__ = ["portfolio"]
