"""The planner worker subprocess: one JSON request per line, killed at its time limit.

Run as `python -m promisecheck.planning.worker --worker`; `PlannerProcess` starts and reuses it.
"""
from __future__ import annotations

import json
import os
import select
import signal
import subprocess
import sys
import time
import traceback
import weakref
from fractions import Fraction
from typing import Any, Sequence

from promisecheck.planning.pddl import (
    read_pddl,
)
from promisecheck.planning.results import DEFAULT_EPSILON, PLANNERS, PlanningError

# --------------------------------------------------------------------------------------------
# The worker subprocess
# --------------------------------------------------------------------------------------------

def _kill_group(proc: subprocess.Popen) -> None:
    """SIGKILL the worker and what it started (Aries' server): its own process group."""
    if proc.poll() is None:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:  # pragma: no cover - raced with its exit
            pass
    proc.wait()
    for stream in (proc.stdin, proc.stdout):
        if stream is not None:
            stream.close()


class PlannerProcess:
    """One planner worker (`python -m promisecheck.planning.worker --worker`), reused across
    calls.  A call that overruns its limit kills the worker's process group; the next call
    starts a fresh worker.  Start-up (importing unified-planning, about 2 s) is not counted
    against a call's limit; it is bounded by `startup_timeout`."""

    def __init__(self, startup_timeout: float = 60.0) -> None:
        self.startup_timeout = startup_timeout
        self._proc: subprocess.Popen | None = None
        self._finalizer: weakref.finalize | None = None
        self._buffer = b""
        self.starts = 0

    def _start(self) -> subprocess.Popen:
        proc = subprocess.Popen([sys.executable, "-m", "promisecheck.planning.worker", "--worker"],
                                stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                stderr=subprocess.DEVNULL, start_new_session=True)
        self._proc, self._buffer = proc, b""
        self._finalizer = weakref.finalize(self, _kill_group, proc)
        self.starts += 1
        ready = self._read(time.monotonic() + self.startup_timeout)
        if ready is None or not ready.get("ready"):
            self.kill()
            raise PlanningError(f"the planner worker did not start within "
                                f"{self.startup_timeout} s: {ready}")
        return proc

    def _read(self, deadline: float) -> dict | None:
        """The next answer line, or None at the deadline or when the worker died."""
        fd = self._proc.stdout.fileno()
        while b"\n" not in self._buffer:
            remaining = deadline - time.monotonic()
            if remaining <= 0 or not select.select([fd], [], [], remaining)[0]:
                return None
            chunk = os.read(fd, 1 << 16)
            if not chunk:
                return None
            self._buffer += chunk
        line, self._buffer = self._buffer.split(b"\n", 1)
        return json.loads(line)

    def request(self, message: dict, limit: float) -> tuple[dict | None, str]:
        """Send one request: (answer, "") or (None, why) if it took longer than `limit`
        seconds (the worker is then killed: why = "timeout") or the worker died."""
        proc = self._proc if self._proc is not None and self._proc.poll() is None \
            else self._start()
        try:
            proc.stdin.write((json.dumps(message) + "\n").encode())
            proc.stdin.flush()
        except BrokenPipeError:
            self.kill()
            return None, f"the planner worker died (exit code {proc.returncode})"
        answer = self._read(time.monotonic() + limit)
        if answer is not None:
            return answer, ""
        died = proc.poll()
        self.kill()
        return None, "timeout" if died is None else f"the planner worker died (exit code {died})"

    def kill(self) -> None:
        if self._finalizer is not None:
            self._finalizer()
        self._proc = None

    def close(self) -> None:
        """End the worker: EOF on its input, then kill whatever is left."""
        if self._proc is not None and self._proc.poll() is None:
            try:
                self._proc.stdin.close()
                self._proc.wait(timeout=2.0)
            except (subprocess.TimeoutExpired, BrokenPipeError):
                pass
        self.kill()

    def __enter__(self) -> "PlannerProcess":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _worker_main() -> None:
    """The worker loop: one JSON request per line on stdin, one JSON answer per line on the
    original stdout; the engines' own output goes to stderr (discarded by the parent)."""
    out = os.fdopen(os.dup(1), "w")
    os.dup2(2, 1)
    import warnings
    warnings.simplefilter("ignore")
    from promisecheck.planning.pddl import planning_environment
    env = planning_environment()
    read_pddl(_WARM_UP[0], _WARM_UP[1])   # builds the reader's grammar before the first call
    out.write(json.dumps({"ready": True}) + "\n")
    out.flush()
    for line in sys.stdin:
        try:
            answer = _solve_request(env, json.loads(line))
        except Exception:  # noqa: BLE001 - every failure is reported as an answer
            answer = {"status": "EXCEPTION", "message": traceback.format_exc(limit=4)}
        out.write(json.dumps(answer) + "\n")
        out.flush()


_WARM_UP = ("(define (domain w) (:requirements :durative-actions) (:predicates (p)))",
            "(define (problem w) (:domain w) (:init (p)) (:goal (p)))")


def _choose(env: Any, problem: Any) -> str | None:
    """The first planner of PLANNERS that is installed and supports the problem's kind."""
    for name in PLANNERS:
        try:
            if env.factory.engine(name).supports(problem.kind):
                return name
        except (KeyError, ImportError):
            continue
    return None


def _solve_request(env: Any, req: dict) -> dict:
    """Plan one problem in the worker (names as unified-planning read them)."""
    t0 = time.monotonic()
    problem = read_pddl(req["domain"], req["problem"], None, req.get("renames"))
    name = req["planner"] if req["planner"] != "auto" else _choose(env, problem)
    if name is None:
        return {"status": "NO_PLANNER", "message": f"no installed planner supports {problem.kind}"}
    eps = Fraction(req["epsilon"]) if req.get("epsilon") else DEFAULT_EPSILON[name]
    problem.epsilon = eps
    kwargs: dict[str, Any] = {} if name == "tamer" else {"timeout": req["timeout"]}
    with open(os.devnull, "w") as sink, env.factory.OneshotPlanner(name=name) as engine:
        if name == "aries":
            kwargs["output_stream"] = sink   # else Aries leaves a log file in /tmp per call
        result = engine.solve(problem, **kwargs)
    logs = "; ".join(str(m.message) for m in (result.log_messages or []))[:2000]
    return {"status": result.status.name, "planner": name, "epsilon": str(eps),
            "seconds": time.monotonic() - t0, "plan": _plan_json(result.plan), "message": logs}


def _plan_json(plan: Any) -> list | str | None:
    if plan is None:
        return None
    if not hasattr(plan, "timed_actions"):
        return f"expected a time-triggered plan, got {type(plan).__name__}"
    return [[str(start), ai.action.name, [str(p) for p in ai.actual_parameters],
             str(duration if duration is not None else 0)]
            for start, ai, duration in plan.timed_actions]



def main(argv: Sequence[str] | None = None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    if args == ["--worker"]:
        _worker_main()
        return 0
    print("usage: python -m promisecheck.planning.worker --worker", file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main())
