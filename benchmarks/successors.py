"""The explicit search's speed, this tree against an older revision, side by side in one run
(interleaved, medians of --repeats): seconds for `explore(xenonite(R, C), depth,
properties=PROPERTIES)` — every state within `depth` steps, every claim on each.

    python benchmarks/successors.py --base REV [--sizes 2x2:30,3x5:3] [--repeats 3]

Each size is ROBOTSxCONTAINERS:DEPTH.  Each measurement is its own process and says which
file it imported; the states counted must agree between the two trees.
"""
from __future__ import annotations

import argparse
import statistics
import tempfile
from pathlib import Path

from build_time import export, run_child

CHILD = r"""
import json, sys, time
sys.path.insert(0, sys.argv[1]) if sys.argv[1] else None
import promisecheck.model.executive as ex
from promisecheck.proofs.explicit import explore
from promisecheck.properties.claims import PROPERTIES
from promisecheck.scenarios.xenonite import xenonite
r, c, d = int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4])
scn = xenonite(robots=r, containers=c)
t = time.perf_counter()
exp = explore(scn, d, properties=PROPERTIES, max_states=10_000_000)
print(json.dumps({"file": ex.__file__, "states": exp.counts[-1], "s": time.perf_counter() - t,
                  "hits": sorted(p for p, h in exp.hits.items() if h)}))
"""


def measure(path: str, r: int, c: int, d: int) -> dict:
    return run_child(CHILD, path, r, c, d)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--base", required=True, help="the older revision (git)")
    ap.add_argument("--sizes", default="2x2:30,3x5:3")
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        old = str(export(args.base, Path(tmp)))
        for size in args.sizes.split(","):
            rc, d = size.split(":")
            r, c = map(int, rc.split("x"))
            runs: dict[str, list[dict]] = {"base": [], "this": []}
            for _ in range(args.repeats):
                runs["base"].append(measure(old, r, c, int(d)))
                runs["this"].append(measure("", r, c, int(d)))
            states = {x["states"] for v in runs.values() for x in v}
            hits = {tuple(x["hits"]) for v in runs.values() for x in v}
            if len(states) != 1 or len(hits) != 1:
                raise SystemExit(f"{size}: the trees disagree: states {states}, violated {hits}")
            base = statistics.median(x["s"] for x in runs["base"])
            this = statistics.median(x["s"] for x in runs["this"])
            print(f"{size}: {states.pop()} states, violated {list(hits.pop())}; "
                  f"base {base:.2f} s, this {this:.2f} s, ratio {base / this:.2f} x "
                  f"(medians of {args.repeats})", flush=True)


if __name__ == "__main__":
    main()
