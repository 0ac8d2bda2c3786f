"""The cone of influence (Encoding.monitors=False) side by side with the full encoding: BMC
depth reached in a budget for the six properties other than promises_achieved, and prover
seconds for one property; each measurement in its own process, interleaved.

    python benchmarks/cone.py [--sizes 2x2,3x5] [--bmc-budget 60] [--prove timeout_soundness:2x2]
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys

CHILD = r"""
import json, sys, time
from promisecheck.encodings.layout import horizon_for_depth
from promisecheck.proofs.bmc import bmc_system
from promisecheck.proofs.system import ScenarioSystem
from promisecheck.proofs.unbounded import prove_system
from promisecheck.proofs.lemmas import candidates
from promisecheck.properties.claims import PROPERTIES
from promisecheck.scenarios.xenonite import xenonite
what, r, c, monitors, arg = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4] == "1", sys.argv[5]
scn = xenonite(robots=r, containers=c)
t = time.perf_counter()
if what == "bmc":
    props = tuple(p for p in PROPERTIES if p != "promises_achieved")
    system = ScenarioSystem(scn, horizon_for_depth(scn, 30), monitors=monitors)
    v = bmc_system(system, props, 30, float(arg))
    bad = sorted(p for p, x in v.items() if x.status == "violated")
    out = {"depth": min([x.depth for p, x in v.items() if p not in bad] or [-1]), "violated": bad}
else:
    system = ScenarioSystem(scn, monitors=monitors)
    v = prove_system(system, candidates(system.enc, (arg,)), (arg,), "kind", 10, 900)[arg]
    out = {"status": str(v.status), "reason": v.reason[:120]}
out["s"] = time.perf_counter() - t
print(json.dumps(out))
"""


def run(*args: str) -> dict:
    done = subprocess.run([sys.executable, "-c", CHILD, *args], check=True, capture_output=True,
                          text=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", default="2x2,3x5")
    ap.add_argument("--bmc-budget", type=float, default=60.0)
    ap.add_argument("--prove", default="timeout_soundness:2x2", help="PROPERTY:RxC, or ''")
    args = ap.parse_args()
    for size in args.sizes.split(","):
        r, c = size.split("x")
        for label, m in (("full", "1"), ("cone", "0")):
            print(f"bmc {size} {label}: {run('bmc', r, c, m, str(args.bmc_budget))}", flush=True)
    if args.prove:
        prop, size = args.prove.split(":")
        r, c = size.split("x")
        for label, m in (("full", "1"), ("cone", "0")):
            print(f"prove {prop} {size} {label}: {run('prove', r, c, m, prop)}", flush=True)


if __name__ == "__main__":
    main()
