"""Encoding build time and BMC depth in a time budget, this tree against an older revision,
side by side in one run (interleaved, medians of --repeats).

    python benchmarks/build_time.py --base REV [--sizes 2x2,3x5] [--repeats 3] [--bmc-budget 60]
    python benchmarks/build_time.py --base REV --entries NAME,NAME [--repeats 3]

For each size: the seconds to build transition 0 of Xenonite (Apr-2022) — `Encoding(scn)`
and `enc.transition(0)`, the part every BMC run pays before its first query — and, with
--bmc-budget S, the depth `check xenonite --engine bmc --depth 20 --budget S` reaches: the
deepest depth whose queries all came back within S seconds, from BMC's progress reports.
(Until 17 December 2026 this was the smallest depth among the verdicts, which a property
violated at depth 6 capped at 6.)  The old revision is exported with `git
archive` into a temporary folder and imported from there (each measurement is its own
process, and says which file it imported).  With --entries, whole BMC runs on catalogue
entries instead (seconds, and whether the two trees' verdicts agree).
"""
from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FOLDERS = ("model", "encodings", "properties", "proofs", "scenarios", "planning", "cli", "testing")

CHILD = r"""
import json, sys, time
sys.path.insert(0, sys.argv[1]) if sys.argv[1] else None
import promisecheck.encodings.transition as tr
from promisecheck.scenarios.xenonite import xenonite
r, c, budget = int(sys.argv[2]), int(sys.argv[3]), float(sys.argv[4])
out = {"file": tr.__file__}
scn = xenonite(robots=r, containers=c)
t = time.perf_counter()
enc = tr.Encoding(scn)
enc.transition(0)
out["build_s"] = time.perf_counter() - t
if budget > 0:
    from promisecheck.proofs.bmc import bmc
    done = []
    bmc(scn, depth=20, budget=budget,
        progress=lambda p: done.append((p.depth, p.seconds)) if p.depth >= 0 and not p.building else None)
    out["depth"] = max([d for d, s in done if s <= budget] + [-1])
print(json.dumps(out))
"""


def export(rev: str, into: Path) -> Path:
    """The tree of `rev` as an importable `promisecheck` package under into/pkg."""
    src = into / "src"
    src.mkdir()
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", rev], check=True, capture_output=True)
    subprocess.run(["tar", "-x", "-C", str(src)], input=archive.stdout, check=True)
    pkg = into / "pkg" / "promisecheck"
    pkg.mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    for f in FOLDERS:
        if (src / f).is_dir():
            (pkg / f).symlink_to(src / f)
    return into / "pkg"


def run_child(child: str, path: str, *args: object) -> dict:
    """Run `child` (a script printing one JSON object with the "file" it imported) in its own
    process against the tree at `path` ("" for this tree), and check which tree it imported."""
    done = subprocess.run([sys.executable, "-c", child, path, *map(str, args)],
                          check=True, capture_output=True, text=True)
    out = json.loads(done.stdout.strip().splitlines()[-1])
    want = path or str(ROOT)
    if not out["file"].startswith(want):
        raise SystemExit(f"imported {out['file']}, expected a file under {want}")
    return out


def measure(path: str, r: int, c: int, budget: float) -> dict:
    return run_child(CHILD, path, r, c, budget)


ENTRY_CHILD = r"""
import json, sys, time
sys.path.insert(0, sys.argv[1]) if sys.argv[1] else None
import promisecheck.proofs.bmc as b
from promisecheck.scenarios.catalogue import entry
e = entry(sys.argv[2])
scn = e.scenario()
t = time.perf_counter()
v = b.bmc(scn, depth=e.depth)
print(json.dumps({"file": b.__file__, "seconds": time.perf_counter() - t,
                  "verdicts": {p: [str(x.status), x.depth] for p, x in v.items()}}))
"""


def entries(old: str, names: list[str], repeats: int, base: str) -> None:
    """Whole BMC runs on catalogue entries (all seven properties to the entry's depth), the
    two trees interleaved; the verdicts must agree."""
    for name in names:
        runs: dict[str, list[dict]] = {"base": [], "this": []}
        for _ in range(repeats):
            runs["base"].append(run_child(ENTRY_CHILD, old, name))
            runs["this"].append(run_child(ENTRY_CHILD, "", name))
        b = statistics.median(x["seconds"] for x in runs["base"])
        t = statistics.median(x["seconds"] for x in runs["this"])
        same = all(x["verdicts"] == runs["base"][0]["verdicts"] for x in runs["base"] + runs["this"])
        print(f"{name}: BMC to the entry's depth, median of {repeats}: {base} {b:.1f} s, this tree "
              f"{t:.1f} s ({b / t:.2f} x); verdicts {'agree' if same else 'DIFFER'}", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--base", required=True, help="the older revision (git)")
    ap.add_argument("--sizes", default="2x2,3x5")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--bmc-budget", type=float, default=0.0)
    ap.add_argument("--entries", default="", help="catalogue entries (comma-separated): time "
                    "whole BMC runs on them instead of the Xenonite sizes")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        old = str(export(args.base, Path(tmp)))
        if args.entries:
            entries(old, args.entries.split(","), args.repeats, args.base)
            return
        for size in args.sizes.split(","):
            r, c = map(int, size.split("x"))
            runs: dict[str, list[dict]] = {"base": [], "this": []}
            for _ in range(args.repeats):
                runs["base"].append(measure(old, r, c, args.bmc_budget))
                runs["this"].append(measure("", r, c, args.bmc_budget))
            b = statistics.median(x["build_s"] for x in runs["base"])
            t = statistics.median(x["build_s"] for x in runs["this"])
            line = (f"{size}: build of transition 0, median of {args.repeats}: {args.base} {b:.1f} s, "
                    f"this tree {t:.1f} s ({b / t:.2f} x)")
            if args.bmc_budget:
                db = statistics.median(x["depth"] for x in runs["base"])
                dt = statistics.median(x["depth"] for x in runs["this"])
                line += f"; BMC depth in {args.bmc_budget:g} s: {db:g} vs {dt:g}"
            print(line, flush=True)


if __name__ == "__main__":
    main()
