"""z3, Yices 2 and Bitwuzla side by side on a fixed set of BMC queries: median wall time of
`--repeats` runs per (query, solver) and each solver's ratio to z3, in one run.

    python benchmarks/solver_portfolio.py [--repeats 3] [--depths 4,5,6]
        [--solvers z3,yices,bitwuzla] [--without promise_graph_acyclic] [--no-sat]

The queries (proofs/solvers.bmc_query, what BMC asks at depth k):
  - Xenonite 2 × 2 at depths 4..6, every property at once (or all but `--without`): unsat
    to depth 5; from depth 6 on promise_graph_acyclic's violation makes it sat unless left out;
  - catalogue entries with a planted bug, the violated property at its violation depth
    (found first by z3's BMC, not timed): sat, and every solver's model must decode and
    replay on the executive (a row says "replayed" only then).
z3 is given the query's terms (as BMC gives them), Yices 2 the SMT-LIB2 text through
`yices-smt2` (the time includes its start and parse), Bitwuzla the text through its Python
parser (parse included).  Ratios, not absolute seconds, are the result: the machine is shared.
"""
from __future__ import annotations

import argparse
import statistics

from promisecheck.encodings.layout import horizon_for_depth
from promisecheck.proofs.bmc import bmc
from promisecheck.proofs.solvers import ValueModel, bmc_query, smt2_text, solve
from promisecheck.proofs.system import ScenarioSystem
from promisecheck.proofs.verdict import VIOLATED, Counterexample
from promisecheck.properties.claims import PROPERTIES
from promisecheck.scenarios.catalogue import entry
from promisecheck.scenarios.xenonite import xenonite

SAT_CASES = (("promise-late", "promises_kept"), ("bug-reject-to-formulated", "lifecycle_legal"),
             ("bug-take-delayed-resource", "resources_held_exclusively"),
             ("bug-timeout-shorter-than-promise", "timeout_soundness"),
             ("bug-promises-at-formulation", "promise_graph_acyclic"))


def unsat_cases(depths: list[int], without: tuple[str, ...] = ()):
    scn = xenonite(robots=2, containers=2)
    props = [p for p in PROPERTIES if p not in without]
    what = "all" if not without else "all but " + ",".join(without)
    for k in depths:
        system = ScenarioSystem(scn, horizon_for_depth(scn, k))
        yield f"xenonite-2r2c@{k} {what}", system, props, k, ("state", "step")


def sat_cases():
    for name, prop in SAT_CASES:
        scn = entry(name).scenario()
        v = bmc(scn, (prop,), depth=entry(name).depth)[prop]
        if v.status != VIOLATED:
            print(f"skipped {name}: {v.describe()}")
            continue
        system = ScenarioSystem(scn, horizon_for_depth(scn, v.depth))
        kind = "step" if len(v.trace.steps) == v.depth and _on_step(system, prop, v) else "state"
        yield f"{name}@{v.depth} {prop}", system, [prop], v.depth, (kind,)


def _on_step(system, prop, v) -> bool:
    from promisecheck.properties.claims import violation_at
    t = v.trace
    return violation_at(system.scn, prop, "step", t.states, t.steps, len(t.steps) - 1) is not None


def replays(system, prop, kind, k, wanted, values) -> bool:
    at = k - 1 if kind == "step" else k
    return isinstance(system.counterexample(ValueModel(wanted, values), prop, kind, at),
                      Counterexample)


def run_case(label, system, props, k, kinds, solvers, repeats, timeout) -> None:
    assertions, wanted = bmc_query(system, props, k, kinds)
    text = smt2_text(assertions, wanted)
    med, results, ok = {}, {}, {}
    for s in solvers:
        times = []
        for _ in range(repeats):   # back to back; interleaving would be fairer
            ans = solve(s, assertions, wanted, timeout, text)
            times.append(ans.seconds)
        med[s], results[s] = statistics.median(times), ans.result
        ok[s] = ans.result != "sat" or replays(system, props[0], kinds[0], k, wanted, ans.values)
    ratios = "  ".join(f"{s}/z3: {med[s] / med['z3']:.2f}" for s in solvers if s != "z3")
    answers = ", ".join(f"{s} {results[s]}{'' if ok[s] else ' NOT REPLAYED'}" for s in solvers)
    sat_note = " (every model replayed)" if all(ok.values()) and "sat" in results.values() else ""
    print(f"{label:<52}" + "".join(f"{med[s]:>11.2f}s" for s in solvers)
          + f"   {ratios}   {answers}{sat_note}", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--depths", default="4,5,6")
    ap.add_argument("--solvers", default="z3,yices,bitwuzla")
    ap.add_argument("--timeout", type=float, default=600.0)
    ap.add_argument("--without", default="",
                    help="properties left out of the Xenonite queries (promise_graph_acyclic "
                         "is violated at depth 6, so its query is sat from there on)")
    ap.add_argument("--no-sat", action="store_true", help="only the Xenonite queries")
    args = ap.parse_args()
    solvers = args.solvers.split(",")
    assert solvers[0] == "z3", "ratios are to z3: list it first"
    print(f"{'query':<52}" + "".join(f"{s:>12}" for s in solvers) + "   (medians of "
          f"{args.repeats})")
    depths = [int(d) for d in args.depths.split(",") if d]
    without = tuple(x for x in args.without.split(",") if x)
    sats = [] if args.no_sat else list(sat_cases())
    for case in sats + list(unsat_cases(depths, without)):
        run_case(*case, solvers, args.repeats, args.timeout)


if __name__ == "__main__":
    main()
