"""BMC over rounds of chained steps (proofs/chain.py) against plain BMC, side by side.

    python benchmarks/bmc_rounds.py [--sizes 2x2,3x5] [--budget 60] [--repeats 3] [--seeds 5]

For each Xenonite size (Apr-2022, all seven properties) and each encoding — plain (one step
per transition), rounds of every agent once then time (`a,sys`), every agent twice then time
(`2a,sys`) — one process per run, interleaved over --repeats, medians:
- the depth BMC has finished within the budget (transitions for plain, rounds otherwise) and
  the seconds it took, from the engine's own progress reports;
- the sub-steps that depth unrolls (depth × round length);
- steps per mission: over --seeds simulated missions (random scheduler), the median number of
  steps, and of rounds when each mission's steps are packed greedily, in their order, into
  rounds of that shape (an upper bound: reordering commuting steps could pack tighter);
- "mission share": depth / transitions per mission, the part of a median mission BMC covers.
"""
from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys

CHILD = r"""
import json, sys, time
from promisecheck.scenarios.xenonite import xenonite
r, c, budget, mode = int(sys.argv[1]), int(sys.argv[2]), float(sys.argv[3]), sys.argv[4]
scn = xenonite(robots=r, containers=c)
done = []
def progress(p):
    if p.depth >= 0 and not p.building:
        done.append((p.depth, p.seconds))
if mode == "plain":
    from promisecheck.proofs.bmc import bmc
    bmc(scn, depth=60, budget=budget, progress=progress)
else:
    from promisecheck.proofs.chain import chained_bmc
    chained_bmc(scn, depth=60, budget=budget, progress=progress, repeat=int(mode))
inside = [d for d in done if d[1] <= budget] or [(-1, 0.0)]
print(json.dumps({"depth": inside[-1][0], "seconds": inside[-1][1]}))
"""

MODES = {"plain": None, "a,sys": 1, "2a,sys": 2}


def packed(steps, lanes) -> int:
    """Rounds needed for `steps` in order, each round taking at most one step per lane, in
    lane order."""
    rounds, pos = 0, len(lanes)
    for st in steps:
        later = [j for j in range(pos + 1, len(lanes)) if lanes[j] == st.agent]
        if later:
            pos = later[0]
        else:
            rounds, pos = rounds + 1, lanes.index(st.agent)
    return rounds


def missions(r: int, c: int, seeds: int) -> dict[str, float]:
    from promisecheck.model.simulate import simulate
    from promisecheck.proofs.chain import default_round
    from promisecheck.scenarios.xenonite import xenonite
    scn = xenonite(robots=r, containers=c)
    runs = [simulate(scn, seed).steps for seed in range(seeds)]
    out = {"plain": statistics.median(len(s) for s in runs)}
    for mode, rep in MODES.items():
        if rep is not None:
            out[mode] = statistics.median(packed(s, default_round(r, rep)) for s in runs)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", default="2x2,3x5")
    ap.add_argument("--budget", type=float, default=60.0)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--seeds", type=int, default=5)
    a = ap.parse_args()
    for size in a.sizes.split(","):
        r, c = (int(x) for x in size.split("x"))
        per = missions(r, c, a.seeds)
        got: dict[str, list[dict]] = {m: [] for m in MODES}
        for rep in range(a.repeats):
            for mode, repeat in MODES.items():
                arg = "plain" if repeat is None else str(repeat)
                done = subprocess.run([sys.executable, "-c", CHILD, str(r), str(c), str(a.budget),
                                       arg], capture_output=True, text=True, check=True)
                got[mode].append(json.loads(done.stdout.strip().splitlines()[-1]))
                print(f"  {size} {mode:7} run {rep + 1}: {got[mode][-1]}", file=sys.stderr,
                      flush=True)
        print(f"Xenonite {size}, budget {a.budget:g} s, medians of {a.repeats}:")
        print(f"  {'encoding':8} {'depth':>6} {'seconds':>8} {'sub-steps':>10} "
              f"{'per mission':>12} {'mission share':>14}")
        for mode, repeat in MODES.items():
            d = statistics.median(x["depth"] for x in got[mode])
            s = statistics.median(x["seconds"] for x in got[mode])
            length = 1 if repeat is None else r * repeat + 1
            print(f"  {mode:8} {d:6g} {s:8.1f} {d * length:10g} {per[mode]:12g} "
                  f"{d / per[mode]:14.4f}")


if __name__ == "__main__":
    main()
