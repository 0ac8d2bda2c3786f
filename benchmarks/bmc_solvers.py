"""BMC's z3 set-ups side by side: median wall time of several runs per (scenario, solver), and
each solver's ratio to the default, measured in one run on the same machine.

    python benchmarks/bmc_solvers.py [--repeats 3] [--xenonite-depth 4] [--solvers a,b,c]

Ratios, not absolute seconds, are the result: the machines are shared and noisy.
"""
from __future__ import annotations

import argparse
import statistics
import time

from promisecheck.proofs.bmc import SOLVERS, bmc
from promisecheck.properties.claims import PROPERTIES
from promisecheck.scenarios.catalogue import entry
from promisecheck.scenarios.xenonite import xenonite


def cases(xdepth: int) -> list[tuple[str, object, int]]:
    return [("scenario3@20", entry("scenario3").scenario(), 20),
            ("bug-take-delayed-resource@20", entry("bug-take-delayed-resource").scenario(), 20),
            (f"xenonite-2r1c@{xdepth}", xenonite(robots=2, containers=1), xdepth)]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--xenonite-depth", type=int, default=4)
    ap.add_argument("--solvers", default=",".join(SOLVERS))
    args = ap.parse_args()
    solvers = args.solvers.split(",")
    print(f"{'case':<32}" + "".join(f"{s:>18}" for s in solvers) + "   ratios to " + solvers[0])
    for name, scn, depth in cases(args.xenonite_depth):
        med = {}
        for s in solvers:
            times = []
            for _ in range(args.repeats):   # interleaving would be fairer; repeats are back to back
                t0 = time.monotonic()
                verdicts = bmc(scn, PROPERTIES, depth, solver=s)
                times.append(time.monotonic() - t0)
            med[s] = statistics.median(times)
            statuses = sorted({v.status for v in verdicts.values()})
        ratios = "  ".join(f"{s}: {med[s] / med[solvers[0]]:.2f}" for s in solvers[1:])
        cells = "".join(f"{med[s]:>17.2f}s" for s in solvers)
        print(f"{name:<32}{cells}   {ratios}  ({', '.join(statuses)})", flush=True)


if __name__ == "__main__":
    main()
