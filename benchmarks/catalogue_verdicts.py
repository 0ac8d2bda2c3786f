"""Issue 13's catalogue target, measured: for every catalogue entry and safety property, the
explicit search to depth 400 (proved when it exhausts the states and z3 certifies the closed
set; violated with a replayed trace); for what it leaves open, the same search with times
relative to now (proofs/timeshift.py: proved when the shifted states close and z3 certifies
them up to the encoding's horizon); for what is still open, k-induction with a budget.

    python benchmarks/catalogue_verdicts.py [--bfs-budget 60] [--relative-budget 120]
                                            [--kind-budget 30] [--only NAME ...]

One line per (entry, property): each stage's verdict where it ran, with its seconds per
entry; a last line counts the final verdicts.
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
    ap.add_argument("--relative-budget", type=float, default=120.0)
    ap.add_argument("--relative-certify", type=int, default=5_000,
                    help="certify closed sets of shifted states up to this many (z3 takes "
                         "0.05-0.4 s per state)")
    ap.add_argument("--only", nargs="+", default=None, help="these entries only")
    args = ap.parse_args()
    final: Counter = Counter()
    for e in CATALOGUE:
        if args.only and e.name not in args.only:
            continue
        scn = e.scenario()
        t = time.monotonic()
        searched = check_explicit(scn, PROPERTIES, 400, budget=args.bfs_budget,
                                  certify_max_states=50_000)
        lines = {v.property: f"{e.name:<32} {v.property:<27} bfs: {v.status.value}"
                 for v in searched}
        verdict = {v.property: v.status.value for v in searched}
        print(f"# {e.name}: bfs {time.monotonic() - t:.1f} s", flush=True)
        open_ = tuple(n for n in PROPERTIES if verdict[n] not in DECIDED)
        if open_:
            t = time.monotonic()
            for v in check_explicit(scn, open_, 100_000, budget=args.relative_budget,
                                    certify_max_states=args.relative_certify,
                                    time_base="relative"):
                verdict[v.property] = v.status.value
                lines[v.property] += f"; relative: {v.status.value}"
            print(f"# {e.name}: relative {time.monotonic() - t:.1f} s for {len(open_)}",
                  flush=True)
        for name in PROPERTIES:
            if verdict[name] not in DECIDED:
                t = time.monotonic()
                verdict[name] = prove(scn, (name,), "kind", budget=args.kind_budget)[name].status.value
                lines[name] += f"; kind: {verdict[name]} ({time.monotonic() - t:.1f} s)"
            final[verdict[name]] += 1
            print(lines[name], flush=True)
    print("final:", dict(final), flush=True)


if __name__ == "__main__":
    main()
