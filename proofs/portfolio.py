"""`--engine auto`: a bounded search and a prover side by side, in separate processes.

The bounded process runs the explicit breadth-first search first (proofs/explicit.py, at most
BFS_MAX_STATES states and BFS_SHARE of the budget), then the same search with times relative
to now for what it did not decide (proofs/timeshift.py, small scenarios: it proves where the
clock makes the first one endless), and then BMC for the properties the first search left
undecided: on Xenonite the search reaches far deeper per second (depth 50 against BMC's 6
in 60 s on 2 × 2, 6 against 3 on 3 × 5; docs/results.md), BMC stays for scenarios whose levels
outgrow the state limit.  Per property the first definitive answer wins: *violated* (the
search's or BMC's trace, replayed on the executive in that process), or *proved* (the prover's
certificate, re-checked by z3 and yices in the prover process and parsed back here; or the
search's closed state space, confirmed by the z3 encoding there).  When none is definitive,
the verdict is the deepest bounded one ("no counterexample up to depth k") or the
better-informed unknown.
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
from promisecheck.proofs.processes import stop_processes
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


BFS_MAX_STATES = 100_000
"""The bounded process's explicit search stops past this many states (about 1 GB on
Xenonite 2 × 2) and leaves the rest to BMC."""
BFS_SHARE = 0.5
"""With a budget: the share of it the explicit search may use before BMC gets the rest."""
RELATIVE_MAX_STATES = 5_000
"""Then, for what the search left open, the search with times relative to now
(proofs/timeshift.py) stops past this many states: the catalogue's entries close within 500
(docs/results.md), Xenonite 2 × 2 only at about 140,000, more than its certificate can
handle; only its proved and violated verdicts are used."""
RELATIVE_SHARE = 0.25
"""With a budget: the share of it that search may use (only if the first search left time)."""


def _bmc_job(scn: Scenario, props: tuple[str, ...], depth: int, budget: float | None,
             out: mp.Queue, solver: str | None = None) -> None:
    """The bounded process: the explicit search, then BMC for what it left unknown."""
    from promisecheck.proofs.bmc import SOLVERS, bmc
    from promisecheck.proofs.explicit import RELATIVE_DEPTH, check_explicit
    start = time.monotonic()
    searched = {v.property: v for v in check_explicit(
        scn, props, depth, budget=None if budget is None else budget * BFS_SHARE,
        max_states=BFS_MAX_STATES)}
    for name, v in searched.items():
        out.put(("bfs", name, v, None))
    open_ = tuple(n for n in props if searched[n].status not in (PROVED, VIOLATED))
    if open_ and (budget is None or time.monotonic() - start < budget * BFS_SHARE):
        share = None if budget is None else budget * RELATIVE_SHARE
        for v in check_explicit(scn, open_, RELATIVE_DEPTH, budget=share,
                                max_states=RELATIVE_MAX_STATES, time_base="relative"):
            if v.status in (PROVED, VIOLATED):
                out.put(("bfs-relative", v.property, v, None))
    rest = tuple(n for n in props if searched[n].status == UNKNOWN)
    left = None if budget is None else budget - (time.monotonic() - start)
    if rest and (left is None or left > 1.0):
        for name, v in bmc(scn, rest, depth, left, solver=solver or SOLVERS[0]).items():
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
            got[name][engine] = _with_certificate(scn, v, text, engine)
            if progress:
                progress(Progress(v.depth, time.monotonic() - start,
                                  [n for n in props if not _decided(got[n])]))
    except KeyboardInterrupt:   # what was answered stays; the rest is interrupted
        return {n: _best(n, got[n]) if _decided(got[n]) else
                Verdict(n, UNKNOWN, max([v.depth for v in got[n].values()] + [0]), INTERRUPTED)
                for n in props}
    finally:
        stop_processes(jobs)
    return {n: _best(n, got[n]) for n in props}


def _with_certificate(scn: Scenario, v: Verdict, text, engine: str = "pdr") -> Verdict:
    """A prover's proved verdict with its certificate parsed back; without one it is not
    proved.  The searches' proved verdicts (engines "bfs", "bfs-relative") were confirmed by
    the encoding in their own process."""
    if v.status != PROVED or engine in ("bfs", "bfs-relative"):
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
    """Violated or proved first; then the deepest bounded verdict; then any unknown."""
    for status in (VIOLATED, PROVED):
        for v in by_engine.values():
            if v.status == status:
                return v
    bounded = [v for v in by_engine.values() if v.status == HOLDS_TO_DEPTH]
    if bounded:
        return max(bounded, key=lambda v: v.depth)
    reasons = "; ".join(f"{e}: {v.reason}" for e, v in by_engine.items()) or "no engine answered"
    return Verdict(name, UNKNOWN, max([v.depth for v in by_engine.values()] + [-1]), reasons)


__all__ = ["portfolio"]
