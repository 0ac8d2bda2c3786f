"""The provers on the catalogue and on Xenonite: verdict and seconds per property.

    python benchmarks/provers.py --engine pdr --budget 300 scenario3 xenonite:2x2
    python benchmarks/provers.py --engine kind --horizon --locks atomic \
        --property promise_graph_acyclic xenonite:2x2

Each property gets its own budget; a row says proved (certificate re-checked by z3 and
yices), violated (BMC's replayed trace) or unknown with the reason.  `--horizon` proves over
proofs/system.HorizonSystem (states up to the encoding's exact range); `--locks atomic` sets
Options.locks (the older abstraction) on every scenario.
"""
from __future__ import annotations

import argparse
import time
from dataclasses import replace

from promisecheck.model.scenario import compile_scenario
from promisecheck.proofs.unbounded import prove
from promisecheck.properties.claims import PROPERTIES
from promisecheck.scenarios.catalogue import entry
from promisecheck.scenarios.xenonite import xenonite


def scenario(name: str):
    if name.startswith("xenonite:"):
        r, c = name.split(":")[1].split("x")
        return xenonite(robots=int(r), containers=int(c))
    return entry(name).scenario()


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("scenarios", nargs="+")
    ap.add_argument("--engine", default="pdr", choices=("pdr", "kind"))
    ap.add_argument("--budget", type=float, default=300.0)
    ap.add_argument("--property", action="append", default=[])
    ap.add_argument("--horizon", action="store_true")
    ap.add_argument("--locks", choices=("per-mutex", "atomic"), default=None)
    args = ap.parse_args()
    for name in args.scenarios:
        scn = scenario(name)
        if args.locks is not None:
            spec = scn.spec
            scn = compile_scenario(replace(spec, options=replace(spec.options, locks=args.locks)))
        for p in args.property or PROPERTIES:
            t0 = time.monotonic()
            v = prove(scn, (p,), args.engine, budget=args.budget, horizon=args.horizon)[p]
            print(f"{name:<22} {p:<28} {time.monotonic() - t0:7.1f} s  {v.describe()[:160]}",
                  flush=True)


if __name__ == "__main__":
    main()
