"""Sweep points as independent jobs: one Job is everything a worker needs to check one point,
and its result is plain JSON, so jobs run alike in this process, on a local process pool, or
on a Dask cluster (`--cluster ADDRESS`; the optional `[cluster]` extra).

A job carries the scenario's name and xenonite size arguments (the built-in scenarios are
rebuilt on the worker from the installed package), the parameter values of its point, the
properties, the depth and the engine (docs/sweeps.md).
"""
from __future__ import annotations

import json
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass
from multiprocessing import get_context
from typing import Callable, Iterable

from promisecheck.model.errors import InputError, PromisecheckError

ENGINES = ("bmc", "kind", "pdr", "swarm")
SWARM_BUDGET = 120.0
"""Seconds per sweep point of the swarm engine when the sweep gives no --budget (the swarm
searches until its budget is spent or every property is violated)."""
HOLDING = ("proved", "no counterexample up to depth")


@dataclass(frozen=True)
class Job:
    """One sweep point.  `point` is ((name, value), ...) in the order the user gave."""
    scenario: str
    xenonite_args: tuple[tuple[str, object], ...]
    point: tuple[tuple[str, int], ...]
    properties: tuple[str, ...]
    depth: int
    engine: str = "bmc"
    budget: float | None = None

    def key(self) -> str:
        """The point as canonical JSON: what --resume matches finished points by."""
        return json.dumps(dict(self.point), sort_keys=True)

    def setup(self) -> dict:
        """What must agree between a results file and a resumed sweep."""
        return {"scenario": self.scenario, "xenonite_args": dict(self.xenonite_args),
                "properties": list(self.properties), "depth": self.depth, "engine": self.engine}


def build(job: Job):
    """The compiled scenario of the job's point."""
    from promisecheck.model.scenario import compile_scenario
    from promisecheck.proofs.parameters import apply_params, base_spec
    params = dict(job.point)
    spec = apply_params(base_spec(job.scenario, dict(job.xenonite_args), params), params)
    return compile_scenario(spec)


def run_job(job: Job) -> dict:
    """Check one point; the record is JSON (statuses as their printed words, violations with
    the replayed trace as program text).  Bad input at a point is recorded, not raised."""
    from promisecheck.proofs.verdict import INTERRUPTED
    start = time.monotonic()
    try:
        verdicts = {n: _record(v) for n, v in _verdicts(job).items()}
    except PromisecheckError as exc:
        verdicts = {p: {"status": "unknown", "depth": -1, "reason": f"bad point: {exc}",
                        "seconds": 0.0, "text": f"unknown: bad point: {exc}", "trace": None}
                    for p in job.properties}
    if any(v["reason"] == INTERRUPTED for v in verdicts.values()):
        raise KeyboardInterrupt   # an interrupted point is not done: --resume must redo it
    return {"point": dict(job.point), "key": job.key(), **job.setup(),
            "verdicts": verdicts, "seconds": round(time.monotonic() - start, 3)}


def _verdicts(job: Job) -> dict:
    scn = build(job)
    if job.engine == "bmc":
        from promisecheck.proofs.bmc import bmc
        out = bmc(scn, job.properties, job.depth, job.budget)
    elif job.engine == "swarm":   # depth is the BMC bound k from each start state
        from promisecheck.proofs.swarm import swarm
        out = swarm(scn, job.properties, job.depth,
                    SWARM_BUDGET if job.budget is None else job.budget)
    else:
        from promisecheck.proofs.unbounded import prove
        out = prove(scn, job.properties, job.engine, max_k=job.depth, budget=job.budget)
    return {n: (scn, v) for n, v in out.items()}


def _record(pair) -> dict:
    from promisecheck.proofs.trace import format_trace
    scn, v = pair
    trace = None
    if v.trace is not None:
        trace = format_trace(scn, list(v.trace.states), list(v.trace.steps),
                             f"{v.property}: {v.trace.message}")
    return {"status": str(v.status), "depth": v.depth, "reason": v.reason,
            "seconds": round(v.seconds, 3), "text": v.describe(), "trace": trace}


def holds(verdict: dict) -> bool:
    """Proved, or no counterexample up to the depth (never unknown)."""
    return verdict["status"] in HOLDING


def run_jobs(jobs: list[Job], workers: int = 1, cluster: str | None = None,
             on_done: Callable[[dict], None] | None = None) -> list[dict]:
    """Every job's record, in the order they finish; `on_done` is called as each one does."""
    if cluster is not None:
        finished = _on_cluster(jobs, cluster)
    elif workers <= 1:
        finished = (run_job(j) for j in jobs)
    else:
        finished = _on_pool(jobs, workers)
    out = []
    for rec in finished:
        out.append(rec)
        if on_done is not None:
            on_done(rec)
    return out


def _on_pool(jobs: list[Job], workers: int) -> Iterable[dict]:
    """A local process pool (spawned processes: z3 contexts are not shared across a fork)."""
    pool = ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn"))
    try:
        futures = [pool.submit(run_job, j) for j in jobs]
        for f in as_completed(futures):
            yield f.result()
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _on_cluster(jobs: list[Job], address: str) -> Iterable[dict]:
    """A Dask cluster's scheduler at `address` (tcp://host:8786); every worker needs
    promisecheck installed (`pip install promisecheck[cluster]`)."""
    try:
        from distributed import Client
        from distributed import as_completed as dask_completed
    except ImportError:
        raise InputError("--cluster needs Dask: pip install 'promisecheck[cluster]'",
                         source="command line") from None
    try:
        client = Client(address, timeout=10)
    except (OSError, TimeoutError, ValueError) as exc:
        raise InputError(f"--cluster: cannot reach a Dask scheduler at '{address}': {exc}",
                         source="command line") from None
    try:
        futures = client.map(run_job, jobs, pure=False)
        for f in dask_completed(futures):
            yield f.result()
    finally:
        client.close()


def job_dict(job: Job) -> dict:
    return asdict(job)


__all__ = ["Job", "run_job", "run_jobs", "build", "holds", "ENGINES", "HOLDING", "job_dict"]
