"""Does the TIL rule (Options.til_planning, docs/cx.md §9.3) affect Xenonite?  Seeded runs with
the option off and on: makespans, and in the runs with it on, the commits it blocked (the plan
library has a plan for the goal, but a visible promise's TIL breaks it), by goal class, and
how many of those another agent's lock would have rejected anyway.

    python benchmarks/til_xenonite.py [--seeds 5] [--robots 3] [--containers 5]
        [--scheduler effects-first|random]
"""
from __future__ import annotations

import argparse
from collections import Counter

from promisecheck.model.executive import choose_plan
from promisecheck.model.simulate import simulate
from promisecheck.scenarios.xenonite import xenonite

COMMITS = ("formulate_goals", "retry_next_child")


def blocked_commits(on, off, run) -> tuple[Counter, Counter]:
    """Commits of the run (with the option on) the rule made fail planning, by family; and of
    those, the ones where another agent held one of the goal's base resources (without the
    rule the goal would have been rejected on that lock at once)."""
    out: Counter = Counter()
    held: Counter = Counter()
    for st, s in zip(run.steps, run.states):
        if st.name not in COMMITS:
            continue
        slot = st.arg("goal")
        if choose_plan(on, s, st.agent, on.slots[slot]) < 0 <= \
                choose_plan(off, s, st.agent, off.slots[slot]):
            family = on.slots[slot].family
            out[family] += 1
            if any(s.lock_owner(r) not in (None, st.agent) for r in on.slots[slot].resources):
                held[family] += 1
    return out, held


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--robots", type=int, default=3)
    ap.add_argument("--containers", type=int, default=5)
    ap.add_argument("--scheduler", choices=("effects-first", "random"), default="effects-first")
    args = ap.parse_args()
    for conf in ("apr2022", "dec2021"):
        off = xenonite(conf, robots=args.robots, containers=args.containers)
        on = off.with_options(til_planning=True)
        for seed in range(args.seeds):
            r_off = simulate(off, seed, scheduler=args.scheduler)
            r_on = simulate(on, seed, scheduler=args.scheduler)
            blocked, held = blocked_commits(on, off, r_on)
            print(f"{conf} {args.scheduler} seed {seed}: makespan off {r_off.makespan} ({r_off.status}), "
                  f"on {r_on.makespan} ({r_on.status}); blocked commits "
                  f"{sum(blocked.values())} {dict(blocked)}, a resource held {dict(held)}",
                  flush=True)


if __name__ == "__main__":
    main()
