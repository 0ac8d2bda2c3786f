"""Issue 13's catalogue target, measured: for every catalogue entry and safety property, the
explicit search to depth 400 (proved when it exhausts the states and z3 certifies the closed
set; violated with a replayed trace), and for what it leaves open, k-induction with a budget.

    python benchmarks/catalogue_verdicts.py [--bfs-budget 60] [--kind-budget 30] [--only NAME]

One line per (entry, property): the search's verdict, then the prover's where it ran, and its
seconds; a last line counts the final verdicts.
"""
from __future__ import annotations

import argparse
import time
from collections import Counter

from promisecheck.proofs.explicit import check_explicit
from promisecheck.proofs.unbounded import prove
from promisecheck.properties.claims import PROPERTIES
from promisecheck.scenarios.catalogue import CATALOGUE

DECIDED = ("proved", "violated")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--bfs-budget", type=float, default=60.0)
    ap.add_argument("--kind-budget", type=float, default=30.0)
    ap.add_argument("--only", default=None)
    args = ap.parse_args()
    final: Counter = Counter()
    for e in CATALOGUE:
        if args.only and e.name != args.only:
            continue
        scn = e.scenario()
        for v in check_explicit(scn, PROPERTIES, 400, budget=args.bfs_budget,
                                certify_max_states=50_000):
            line, verdict = f"{e.name:<32} {v.property:<27} bfs: {v.status.value}", v.status.value
            if verdict not in DECIDED:
                t = time.monotonic()
                p = prove(scn, (v.property,), "kind", budget=args.kind_budget)[v.property]
                verdict = p.status.value
                line += f"; kind: {verdict} ({time.monotonic() - t:.1f} s)"
            final[verdict] += 1
            print(line, flush=True)
    print("final:", dict(final), flush=True)


if __name__ == "__main__":
    main()
