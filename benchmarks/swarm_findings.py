"""Time to first counterexample for each Xenonite finding: the findings' way (one seeded
simulation with the finding's own seed and scheduler, then the concrete claims along it:
scenarios/findings.py) beside the swarm engine (proofs/swarm.py: no seed given, BMC from
start states on its own missions) on the same scenario, hunting a violation whose message
matches the finding's.  One run each, side by side.

    python benchmarks/swarm_findings.py [--budget 300] [--k 4] [--only NAME]
"""
from __future__ import annotations

import argparse
import time

from promisecheck.proofs.swarm import swarm
from promisecheck.proofs.verdict import VIOLATED
from promisecheck.scenarios.findings import FINDINGS


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--budget", type=float, default=300.0)
    ap.add_argument("--k", type=int, default=4)
    ap.add_argument("--only", default=None)
    args = ap.parse_args()
    print(f"{'finding':<40} {'findings way':>16} {'swarm':>16}   swarm detail")
    for f in FINDINGS:
        if args.only and f.name != args.only:
            continue
        scn = f.scenario()
        t0 = time.monotonic()
        found = f.trace(scn)
        way = time.monotonic() - t0
        t0 = time.monotonic()
        v = swarm(scn, (f.property,), k=args.k, budget=args.budget,
                  accept=lambda c: all(m in c.message for m in f.match))[f.property]
        took = time.monotonic() - t0
        ours = f"{took:7.1f} s d={v.depth:<4}" if v.status == VIOLATED else f"none in {took:.0f} s"
        theirs = f"{way:7.1f} s d={len(found.steps):<4}" if found else "gone"
        print(f"{f.name:<40} {theirs:>16} {ours:>16}   {v.reason[:110]}", flush=True)


if __name__ == "__main__":
    main()
