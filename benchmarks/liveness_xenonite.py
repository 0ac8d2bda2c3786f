"""The liveness search on Xenonite: every property, a size, with or without promises.

    python benchmarks/liveness_xenonite.py ROBOTS CONTAINERS PROMISES(0|1) BUDGET_S MAX_STATES
"""
from __future__ import annotations

import sys
import time

from promisecheck.proofs.lasso import check_liveness
from promisecheck.scenarios.xenonite import xenonite


def main(robots: int, containers: int, promises: bool, budget: float, max_states: int) -> None:
    t0 = time.monotonic()
    scn = xenonite(robots=robots, containers=containers, promises=promises)
    out = check_liveness(scn, ("goals_finish", "waits_end", "no_livelock"), budget=budget,
                         max_states=max_states)
    for p, v in out.items():
        lasso = None if v.trace is None else (len(v.trace.steps), v.trace.loop)
        print(p, v.describe()[:220], lasso)
    print(f"{time.monotonic() - t0:.1f} s")


if __name__ == "__main__":
    a = sys.argv[1:]
    main(int(a[0]), int(a[1]), a[2] == "1", float(a[3]), int(a[4]))
