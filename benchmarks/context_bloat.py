"""Does z3 slow down when earlier work lives in the same context?  Two measurements.

    python benchmarks/context_bloat.py [--repeats 5]

1. The closure questions of a certificate (proofs/explicit.py `_closed_from`) on the catalogue
   entry bug-lock-kept-on-failure, searched with times relative to now (the check of
   tests/test_timeshift.py's longest test): their seconds in a fresh process, and again after
   three Xenonite encodings (2 × 2, 2 × 1, 3 × 2, four transitions each) were built and kept
   in the same process.  Each question is asked of z3's main context (as the certificate
   asked it before it had a context of its own), and, in a second process, of a private
   `z3.Context` that the question's terms are translated into (T once).  Both must give the
   same verdicts.  Then the whole check as shipped (`check_explicit`, seconds end to end;
   its certificate asks in a context of its own, proofs/explicit.py `OwnContext`), fresh
   and beside the same three encodings.
2. The same sweep job (proofs/jobs.py `run_job`, Xenonite 2 × 1, BMC to depth 6, pending
   timeout 30) run --repeats times in one process: seconds of each run.
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys

CLOSURE = r"""
import json, sys, time
import z3
import promisecheck.proofs.explicit as E
from promisecheck.proofs.explicit import check_explicit
from promisecheck.scenarios.catalogue import entry

private, shipped = sys.argv[1] == "private", sys.argv[1] == "shipped"
ctx, cache, spent = z3.Context(), {}, [0.0]


def moved(term):
    got = cache.get(term.get_id())
    if got is None or got[0] is not term:
        got = cache[term.get_id()] = (term, term.translate(ctx))
    return got[1]


def closed_from(system, graph, u, here, trans, after, index, own=None):
    allowed = [index[v] for v in graph.successors(u)]
    extra = z3.Not(z3.Or([after[v] for v in allowed])) if allowed else z3.BoolVal(True)
    if private:
        solver = z3.Then("propagate-values", "solve-eqs", "bit-blast", "sat", ctx=ctx).solver()
        solver.add(moved(here), moved(trans), extra.translate(ctx))
    else:
        solver = E._solver(here, trans, extra)
    t = time.perf_counter()
    res = solver.check()
    spent[0] += time.perf_counter() - t
    return allowed if res == z3.unsat else f"{res} (this benchmark decodes no model)"


if not shipped:
    E._closed_from = closed_from
scn = entry("bug-lock-kept-on-failure").scenario()
props = ("deadlock_freedom", "promise_graph_acyclic", "timeout_soundness")


def one():
    spent[0], t = 0.0, time.perf_counter()
    got = check_explicit(scn, props, budget=300, time_base="relative", depth=10_000,
                         certify_max_states=5_000)
    return round(time.perf_counter() - t if shipped else spent[0], 2), [str(v.status) for v in got]


out = {"fresh": one()}
from promisecheck.proofs.system import ScenarioSystem
from promisecheck.scenarios.xenonite import xenonite
kept = []
for r, c in ((2, 2), (2, 1), (3, 2)):
    system = ScenarioSystem(xenonite(robots=r, containers=c))
    kept.append((system, [system.trans(i) for i in range(4)]))
out["beside three encodings"] = one()
print(json.dumps(out))
"""

SWEEP = r"""
import json, sys, time
from promisecheck.proofs.jobs import Job, run_job
job = Job("xenonite", (("robots", 2), ("containers", 1)), (("pending_timeout", 30),),
          ("deadlock_freedom",), 6, "bmc")
times, statuses = [], set()
for _ in range(int(sys.argv[1])):
    t = time.perf_counter()
    rec = run_job(job)
    times.append(round(time.perf_counter() - t, 2))
    statuses.add(tuple(v["status"] for v in rec["verdicts"].values()))
print(json.dumps({"seconds": times, "statuses": sorted(statuses)}))
"""


def child(code: str, *args: str) -> dict:
    out = subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True)
    if out.returncode != 0:
        raise SystemExit(f"the measuring process failed:\n{out.stderr}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    answers = {}
    for how in ("main", "private", "shipped"):
        got = child(CLOSURE, how)
        answers[how] = {k: v[1] for k, v in got.items()}
        what = ("the whole check as shipped" if how == "shipped"
                else f"closure questions, {how} context")
        print(f"{what}: " + "; ".join(f"{k} {v[0]} s" for k, v in got.items()), flush=True)
    same = len({json.dumps(v, sort_keys=True) for v in answers.values()}) == 1
    print(f"verdicts {'agree' if same else 'DIFFER'}: {answers['main']}")
    got = child(SWEEP, str(args.repeats))
    print(f"one sweep job {args.repeats} times in one process: {got['seconds']} s "
          f"(verdicts {got['statuses']})")


if __name__ == "__main__":
    main()
