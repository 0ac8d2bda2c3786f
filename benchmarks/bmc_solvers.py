"""BMC's solver set-ups side by side: median wall time of several runs per (scenario, solver),
each solver's ratio to the first, measured in one run on the same machine, the repeats
interleaved (solver a, b, c, a, b, c, …) so that a change of load hits every solver alike.
The verdicts of every set-up must agree (status and depth per property); a row says so.

    python benchmarks/bmc_solvers.py [--repeats 3] [--xenonite-depth 4]
        [--solvers incremental-bv,fresh-yices] [--cases scenario3,xenonite-2r2c]

The z3 set-ups (incremental-bv, incremental-smt, fresh-bv) and the other solvers posed each
query afresh as SMT-LIB2 text (fresh-yices, fresh-bitwuzla) are proofs/bmc.py's SOLVERS.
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


def cases(xdepth: int) -> dict[str, tuple[object, int]]:
    return {"scenario3": (entry("scenario3").scenario(), 20),
            "bug-take-delayed-resource": (entry("bug-take-delayed-resource").scenario(), 20),
            "xenonite-2r1c": (xenonite(robots=2, containers=1), xdepth),
            "xenonite-2r2c": (xenonite(robots=2, containers=2), xdepth)}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--xenonite-depth", type=int, default=4)
    ap.add_argument("--solvers", default=",".join(SOLVERS[:3]) + ",fresh-yices")
    ap.add_argument("--cases", default="scenario3,bug-take-delayed-resource,xenonite-2r1c")
    args = ap.parse_args()
    solvers = args.solvers.split(",")
    table = cases(args.xenonite_depth)
    print(f"{'case':<32}" + "".join(f"{s:>16}" for s in solvers) + "   ratios to " + solvers[0])
    for name in args.cases.split(","):
        scn, depth = table[name]
        times: dict[str, list[float]] = {s: [] for s in solvers}
        seen: dict[str, object] = {}
        for _ in range(args.repeats):
            for s in solvers:
                t0 = time.monotonic()
                verdicts = bmc(scn, PROPERTIES, depth, solver=s)
                times[s].append(time.monotonic() - t0)
                seen[s] = sorted((p, str(v.status), v.depth) for p, v in verdicts.items())
        med = {s: statistics.median(v) for s, v in times.items()}
        agree = "verdicts agree" if len({str(v) for v in seen.values()}) == 1 else "VERDICTS DIFFER"
        ratios = "  ".join(f"{s}: {med[s] / med[solvers[0]]:.2f}" for s in solvers[1:])
        cells = "".join(f"{med[s]:>15.2f}s" for s in solvers)
        print(f"{name + '@' + str(depth):<32}{cells}   {ratios}  ({agree})", flush=True)


if __name__ == "__main__":
    main()
