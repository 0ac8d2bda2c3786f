"""The xenonite-stalled-robot-deadlock finding under each lock protocol and promise expiry:
per seed, whether a robot stalled and the first deadlock message (issue 12 items 1 and 3).

    python benchmarks/stalled_robot.py [--seeds 10]
"""
from __future__ import annotations

import argparse
import dataclasses

from promisecheck.model.scenario import compile_scenario
from promisecheck.model.simulate import simulate
from promisecheck.properties.claims import violation_at
from promisecheck.scenarios.findings import finding


def first_deadlock(scn, seed: int) -> tuple[bool, str | None]:
    run = simulate(scn, seed, scheduler="random", time_bound=1500)
    stalled = any(st.name == "stall_agent" for st in run.steps)
    for i in range(len(run.states)):
        msg = violation_at(scn, "deadlock_freedom", "state", run.states, run.steps, i)
        if msg:
            return stalled, msg
    return stalled, None


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=10)
    args = ap.parse_args()
    base = finding("xenonite-stalled-robot-deadlock").scenario()
    for locks in ("per-mutex", "atomic"):
        for expiry in ("by-promiser", "global"):
            opts = dataclasses.replace(base.spec.options, locks=locks, promise_expiry=expiry)
            scn = compile_scenario(dataclasses.replace(base.spec, options=opts))
            rows = [first_deadlock(scn, seed) for seed in range(args.seeds)]
            dead = sum(msg is not None for _, msg in rows)
            print(f"locks={locks} promise_expiry={expiry}: {dead} of {args.seeds} runs deadlock")
            for seed, (stalled, msg) in enumerate(rows):
                print(f"  seed {seed}: stalled={stalled} {msg or 'no deadlock'}")


if __name__ == "__main__":
    main()
