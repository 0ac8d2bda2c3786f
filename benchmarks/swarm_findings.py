"""Time to first counterexample for each Xenonite finding: the findings' way (one seeded
simulation with the finding's own seed and scheduler, then the concrete claims along it:
scenarios/findings.py) beside the swarm engine (proofs/swarm.py: no seed given, BMC from
start states on its own missions) on the same scenario, hunting a violation whose message
matches the finding's.  One run each, side by side; `--both` adds the swarm without judging
its missions themselves (BMC from start states only, as before that was added); `--bfs` adds
the explicit search from the initial state (proofs/explicit.py: exhaustive, the first violation
of the property at the minimal depth, whichever instance it is: "match" says whether its
message is the finding's); `--no-swarm` leaves the swarm out.

    python benchmarks/swarm_findings.py [--budget 300] [--k 4] [--only NAME] [--both] [--bfs]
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
    ap.add_argument("--both", action="store_true")
    ap.add_argument("--bfs", action="store_true")
    ap.add_argument("--no-swarm", action="store_true")
    args = ap.parse_args()
    extra = f" {'swarm, BMC only':>16}" if args.both else ""
    extra += f" {'bfs from init':>24}" if args.bfs else ""
    print(f"{'finding':<40} {'findings way':>16} {'swarm':>16}{extra}   swarm detail")
    for f in FINDINGS:
        if args.only and f.name != args.only:
            continue
        scn = f.scenario()
        t0 = time.monotonic()
        found = f.trace(scn)
        way = time.monotonic() - t0
        ours, v = ("skipped", None) if args.no_swarm else _swarm(scn, f, args, True)
        if args.both:
            ours += " " + f"{_swarm(scn, f, args, False)[0]:>16}"
        if args.bfs:
            ours += " " + f"{_bfs(scn, f, args):>24}"
        theirs = f"{way:7.1f} s d={len(found.steps):<4}" if found else "gone"
        print(f"{f.name:<40} {theirs:>16} {ours:>16}   {v.reason[:110] if v else ''}", flush=True)


def _swarm(scn, f, args, check_missions: bool):
    t0 = time.monotonic()
    v = swarm(scn, (f.property,), k=args.k, budget=args.budget, check_missions=check_missions,
              accept=lambda c: all(m in c.message for m in f.match))[f.property]
    took = time.monotonic() - t0
    return (f"{took:7.1f} s d={v.depth:<4}" if v.status == VIOLATED else f"none in {took:.0f} s"), v


def _bfs(scn, f, args) -> str:
    from promisecheck.proofs.explicit import check_explicit
    t0 = time.monotonic()
    [v] = check_explicit(scn, (f.property,), 400, budget=args.budget, max_states=10_000_000)
    took = time.monotonic() - t0
    if v.status != VIOLATED:
        return f"none in {took:.0f} s (d {v.depth})"
    match = "match" if all(m in v.reason for m in f.match) else "other"
    return f"{took:7.1f} s d={v.depth:<4} {match}"


if __name__ == "__main__":
    main()
