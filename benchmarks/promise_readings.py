"""Xenonite promise statistics under both readings of "a promise is kept", per goal class and
promised literal, over simulated runs (issue 12 item 5).

    python benchmarks/promise_readings.py [--seeds 5] [--robots 3] [--containers 5]
                                          [--locks per-mutex|atomic] [--json]
                                          [--configuration apr2022|dec2021]
                                          [--param NAME=VALUE ...]

--param sets a sweep parameter (docs/sweeps.md), e.g. 'offset[DELIVER-MACHINE1:1]=24'.

kept      the literal is in effect in the promiser's view at its valid-at V (promises_kept:
          judged when time passes V while the promise exists, or when its goal completes
          at or before V and withdraws it);
achieved  the literal was in effect in the promiser's view at some time t with made < t ≤ V
          while the promise existed, made = the formulation time (cx): Goal.achieved, the
          history the promises_achieved claim reads (executive.note_achieved); for a
          do-not-invalidate promise that outlives its goal (an orphan), which the claim does
          not judge, the same test is applied here to the orphan's states.
A promise counts once it became visible (its goal was dispatched).  "judged" counts the
promises promises_kept judges (the others were withdrawn by a failure or outlived the run).
"""
from __future__ import annotations

import argparse
import dataclasses
import json
from collections import defaultdict

from promisecheck.model.executive import goal_ref, promises, view
from promisecheck.model.scenario import compile_scenario
from promisecheck.model.simulate import Run, simulate
from promisecheck.proofs.parameters import apply_params, check_names
from promisecheck.scenarios.xenonite import CONFIGURATIONS, xenonite_spec


def _in_effect(run: Run, s, p) -> bool:
    return (p.atom in view(run.scenario, s, p.goal.agent)) != p.negated


def readings(run: Run) -> dict[tuple[str, str], list[int]]:
    """(goal class, literal) → [visible, judged, kept, achieved]."""
    scn = run.scenario
    seen: dict[tuple, object] = {}
    judged: dict[tuple, bool] = {}
    orphan_achieved: set[tuple] = set()
    for s, st, s2 in zip(run.states, run.steps, run.states[1:]):
        for p in promises(scn, s):
            key = (p.goal, p.template)
            seen.setdefault(key, p)
            offset = scn.slots[p.goal.slot].promises[p.template].offset
            if (p in s.agents[p.goal.agent].orphans and _in_effect(run, s, p) and offset > 0
                    and s.now <= p.valid_at and s2.now > p.valid_at - offset):
                orphan_achieved.add(key)
            if key in judged:
                continue
            passes = st.name == "advance_time" and s.now <= p.valid_at < s2.now
            done = (st.name == "complete_goal" and st.agent == p.goal.agent
                    and key not in {(q.goal, q.template) for q in promises(scn, s2)})
            if passes or done:
                judged[key] = _in_effect(run, s, p)
    out: dict[tuple[str, str], list[int]] = defaultdict(lambda: [0, 0, 0, 0])
    achieved = {(goal_ref(a, ag.goal), t) for s in run.states for a, ag in enumerate(s.agents)
                if ag.goal is not None for t in ag.goal.achieved}
    for key, p in seen.items():
        cls = scn.slots[p.goal.slot].name.split("(")[0]
        lit = f"{'not ' if p.negated else ''}({p.atom[0]} {' '.join(p.atom[1])})"
        row = out[(cls, lit)]
        row[0] += 1
        row[1] += key in judged
        row[2] += judged.get(key, False)
        row[3] += key in achieved or key in orphan_achieved
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--robots", type=int, default=3)
    ap.add_argument("--containers", type=int, default=5)
    ap.add_argument("--locks", default="per-mutex", choices=["per-mutex", "atomic"])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--configuration", choices=CONFIGURATIONS)
    ap.add_argument("--param", action="append", default=[], metavar="NAME=VALUE")
    args = ap.parse_args()
    params = {n: int(v) for n, _, v in (p.partition("=") for p in args.param)}
    table = {}
    for cfg in [args.configuration] if args.configuration else CONFIGURATIONS:
        spec = xenonite_spec(cfg, args.robots, args.containers)
        check_names(spec, True, list(params))
        spec = apply_params(spec, params)
        scn = compile_scenario(dataclasses.replace(
            spec, options=dataclasses.replace(spec.options, locks=args.locks)))
        total: dict[tuple[str, str], list[int]] = defaultdict(lambda: [0, 0, 0, 0])
        for seed in range(args.seeds):
            for k, row in readings(simulate(scn, seed, time_bound=1500)).items():
                total[k] = [a + b for a, b in zip(total[k], row)]
        table[cfg] = {f"{c} {lit}": dict(zip(("visible", "judged", "kept", "achieved"), r))
                      for (c, lit), r in sorted(total.items())}
    if args.json:
        print(json.dumps(table, indent=1))
        return
    for cfg, rows in table.items():
        given = "".join(f", {k}={v}" for k, v in params.items())
        print(f"{cfg} ({args.robots} robots x {args.containers} containers, {args.seeds} seeds, "
              f"locks {args.locks}{given}): visible / judged / kept / achieved")
        for name, r in rows.items():
            print(f"  {name:<58} {r['visible']:>4} {r['judged']:>4} {r['kept']:>4} {r['achieved']:>4}")


if __name__ == "__main__":
    main()
