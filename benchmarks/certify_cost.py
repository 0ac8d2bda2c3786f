"""Where a closed set's certificate spends its time, per visited state (proofs/explicit.py).

    python benchmarks/certify_cost.py [--robots 2] [--containers 2] [--locks atomic]
                                      [--first 1000] [--count 10] [--stride 1] [--property P]
                                      [--solvers]

Runs the search with times relative to now on Xenonite (Apr-2022) until it closes, then for
`--count` visited states from index `--first` on, times the three questions `certify_closed`
asks of each (a fresh z3 solver each): the closure (`_closed_from`, with the number of solves
it needed; in a z3 context of its own, as the certificate asks it), the state claims and the
step claims of the properties the search did not violate (in the main context); and, for
comparison, the step claims asked of the closure's solver after its check.

`--solvers`: instead, the closure question of each of those states (its graph successors),
asked of z3's QF_BV set-up and of `member_solver` (proofs/closed_set.py) side by side, and of
Yices 2 in one incremental run for all of them, one run per state, and the way the
certificate asks them (proofs/certificate.py `yices_check_goals`: incremental runs with T
applied to each state's values).
"""
from __future__ import annotations

import argparse
import statistics
import time
from dataclasses import replace

import z3

from promisecheck.model.scenario import compile_scenario
from promisecheck.proofs import explicit
from promisecheck.proofs.certificate import (
    Condition,
    _run_yices,
    smt2_script,
    yices_check_condition,
    yices_check_goals,
)
from promisecheck.proofs.closed_set import Lazy, member_solver, state_vars
from promisecheck.proofs.system import bad_or_false
from promisecheck.proofs.timeshift import RelativeTimeSystem
from promisecheck.properties.claims import PROPERTIES
from promisecheck.scenarios.xenonite import xenonite


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--robots", type=int, default=2)
    ap.add_argument("--containers", type=int, default=2)
    ap.add_argument("--locks", choices=("per-mutex", "atomic"), default="atomic")
    ap.add_argument("--first", type=int, default=1000)
    ap.add_argument("--count", type=int, default=10)
    ap.add_argument("--stride", type=int, default=1,
                    help="take every STRIDE-th visited state from --first on")
    ap.add_argument("--property", action="append", default=None,
                    help="certify only these (default: every property the search did not violate)")
    ap.add_argument("--solvers", action="store_true",
                    help="compare the solver set-ups on the closure questions")
    a = ap.parse_args()
    spec = xenonite(robots=a.robots, containers=a.containers).spec
    scn = compile_scenario(replace(spec, options=replace(spec.options, locks=a.locks)))
    system = RelativeTimeSystem(scn)
    exp = explicit.explore_system(system, 100_000, budget=600, max_states=400_000)
    held = tuple(p for p in (a.property or PROPERTIES)
                 if explicit.first_violation(exp, p) is None)
    print(f"{exp.status}: {exp.graph.number_of_nodes()} classes; not violated: {', '.join(held)}")
    trans = system.trans(0)
    bad_state = z3.Or([bad_or_false(system, n, "state", 0) for n in held])
    bad_step = z3.Or([bad_or_false(system, n, "step", 0) for n in held])
    everything = list(exp.graph.nodes)
    index = {s: i for i, s in enumerate(everything)}
    nodes = everything[a.first:a.first + a.count * a.stride:a.stride]
    after = Lazy(lambda i: system.state_is(1, everything[i]))
    if a.solvers:
        compare_solvers(system, exp, nodes, index, after, trans)
        return
    rows = []
    for u in nodes:
        here = system.state_is(0, u)
        solves = [0]
        own = explicit.OwnContext()        # as the certificate asks: in a context of its own
        ask = own.solver

        def counting(*xs, _solves=solves, _ask=ask):
            _solves[0] += 1
            return _ask(*xs)
        own.solver = counting
        t = time.monotonic()
        closed = explicit._closed_from(system, exp.graph, u, here, trans, after, index, own)
        closure = time.monotonic() - t
        t = time.monotonic()
        explicit._refuted("", z3_solver(here), bad_state)
        state = time.monotonic() - t
        t = time.monotonic()
        explicit._refuted("", z3_solver(here, trans), bad_step)
        step = time.monotonic() - t
        shared = z3_solver(here, trans)
        shared.check()
        t = time.monotonic()
        with shared:
            shared.add(bad_step)
            shared.check()
        rows.append((closure, solves[0], state, step, time.monotonic() - t,
                     isinstance(closed, list)))
    med = [statistics.median(r[i] for r in rows) for i in range(5)]
    print(f"medians over {len(rows)} classes: closure {med[0]:.2f} s ({med[1]:g} solves), "
          f"state claims {med[2]:.2f} s, step claims {med[3]:.2f} s "
          f"({med[4]:.2f} s on the closure's solver); closed: {sum(r[5] for r in rows)}")


def compare_solvers(system, exp, nodes, index, after, trans) -> None:
    goals, rows = [], []
    for u in nodes:
        here = system.state_is(0, u)
        nxt = z3.Or([after[index[v]] for v in exp.graph.successors(u)] or [z3.BoolVal(False)])
        goals.append(z3.Implies(here, nxt))
        row = []
        for make in (lambda: z3.SolverFor("QF_BV"), member_solver):
            s = make()
            t = time.monotonic()
            s.add(here, trans, z3.Not(nxt))
            assert s.check() == z3.unsat
            row.append(time.monotonic() - t)
        script = smt2_script(z3.And(here, trans, z3.Not(nxt)))
        for flags in ([], DELEGATE):
            t = time.monotonic()
            assert _run_yices(script, flags, None) == ["unsat"]
            row.append(time.monotonic() - t)
        rows.append(row)
    t = time.monotonic()
    assert yices_check_condition(Condition("closure", (trans,), tuple(goals)), None) == "unsat"
    incremental = (time.monotonic() - t) / len(goals)
    t = time.monotonic()
    assert yices_check_goals(Condition("closure", (trans,), tuple(goals), state_vars(system)),
                             None) == "unsat"
    applied = (time.monotonic() - t) / len(goals)
    med = [statistics.median(r[i] for r in rows) for i in range(4)]
    total = [sum(r[i] for r in rows) for i in range(4)]
    print(f"closure questions of {len(rows)} states, seconds per state (median; total): "
          f"z3 QF_BV {med[0]:.3f} ({total[0]:.1f}), member_solver {med[1]:.3f} ({total[1]:.1f}), "
          f"ratio of totals {total[1] / total[0]:.2f}; yices one run per state {med[2]:.3f} "
          f"({total[2]:.1f}), the same with {' '.join(DELEGATE)} {med[3]:.3f} "
          f"({total[3]:.1f}, ratio {total[3] / total[2]:.2f}), one incremental run "
          f"{incremental:.3f} a state ({incremental * len(goals):.1f}), incremental with T "
          f"applied to each state's values (yices_check_goals) {applied:.3f} a state "
          f"({applied * len(goals):.1f})")


z3_solver = explicit._solver
DELEGATE = ["--delegate=y2sat"]
"""Yices' newer SAT solver, against its default, for the runs of one state each."""


if __name__ == "__main__":
    main()
