"""`promisecheck synthesize`: the smallest (or largest) value of one parameter for which a
property holds.

First a grid over the range is checked (in parallel, as sweep jobs); bisection runs only when
the verdicts on that grid are monotone (violated below, holding above; mirrored for
--largest), and only inside the one grid interval where the verdict flips.  A non-monotone
grid is reported with both witnesses.  The answer carries the verdict at the answer (a proof,
or the bounded check named as such) and the replayed counterexample just beyond it.
"""
from __future__ import annotations

import argparse
import sys
from dataclasses import replace

from promisecheck.cli.sweep import EXIT_OK, EXIT_UNKNOWN, EXIT_VIOLATED, make_jobs, parse_range
from promisecheck.model.errors import InputError
from promisecheck.proofs.jobs import Job, holds, run_job, run_jobs

CLI = "command line"


def grid_values(lo: int, hi: int, count: int) -> list[int]:
    """`count` values spread evenly over lo..hi, both ends included."""
    if hi - lo + 1 <= count:
        return list(range(lo, hi + 1))
    step = (hi - lo) / (count - 1)
    return sorted({lo + round(i * step) for i in range(count)})


def cmd_synthesize(args: argparse.Namespace) -> int:
    if len(args.property) != 1:
        raise InputError("--property: synthesize searches for one property", source=CLI)
    values = parse_range(args.range or "0..40", "--range")
    if args.grid < 2:
        raise InputError("--grid: expected at least 2 points", source=CLI)
    prop, name = args.property[0], args.param
    jobs = make_jobs(args, [(name, grid_values(values[0], values[-1], args.grid))])
    records = run_jobs(jobs, args.workers, args.cluster, _progress)
    verdict = {r["point"][name]: r["verdicts"][prop] for r in records}
    search = Search(jobs[0], name, prop, args.largest, verdict)
    return search.run()


def _progress(rec: dict) -> None:
    (k, v), = rec["point"].items()
    (p, ver), = rec["verdicts"].items()
    print(f"checked {k}={v}: {ver['text']} ({rec['seconds']:.1f} s)", file=sys.stderr, flush=True)


class Search:
    """Verdicts by value; `want` is the side of the range where P should hold."""

    def __init__(self, template: Job, name: str, prop: str, largest: bool,
                 verdict: dict[int, dict]) -> None:
        self.template, self.name, self.prop, self.largest = template, name, prop, largest
        self.verdict = verdict

    def check(self, value: int) -> dict:
        if value not in self.verdict:
            rec = run_job(replace(self.template, point=((self.name, value),)))
            _progress(rec)
            self.verdict[value] = rec["verdicts"][self.prop]
        return self.verdict[value]

    def run(self) -> int:
        grid = sorted(self.verdict)
        unknown = [v for v in grid if self.verdict[v]["status"] == "unknown"]
        if unknown:
            print(f"{self.prop} is unknown at {self.name}={unknown[0]}: "
                  f"{self.verdict[unknown[0]]['text']}; no answer")
            return EXIT_UNKNOWN
        order = grid[::-1] if self.largest else grid    # P expected to hold at the end of order
        flips = [i for i in range(1, len(order)) if holds(self.verdict[order[i]]) !=
                 holds(self.verdict[order[i - 1]])]
        self.print_grid(grid)
        if len(flips) > 1 or (flips and not holds(self.verdict[order[flips[0]]])):
            return self.not_monotone(order)
        if not flips:
            return self.no_flip(order)
        return self.bisect(order[flips[0] - 1], order[flips[0]])

    def print_grid(self, grid: list[int]) -> None:
        cells = ", ".join(f"{v}: {'holds' if holds(self.verdict[v]) else 'violated'}"
                          for v in grid)
        print(f"grid of {self.name} for {self.prop}: {cells}")

    def not_monotone(self, order: list[int]) -> int:
        """Two witnesses: P holds at a but is violated at b further along the order."""
        a = next(v for v in order if holds(self.verdict[v]))
        b = next(v for v in order[order.index(a):] if not holds(self.verdict[v]))
        print(f"not monotone: {self.prop} holds at {self.name}={a} but is violated at "
              f"{self.name}={b}; no bisection")
        self.witness(a)
        self.witness(b)
        return EXIT_VIOLATED

    def no_flip(self, order: list[int]) -> int:
        if holds(self.verdict[order[0]]):
            word = "largest" if self.largest else "smallest"
            print(f"{self.prop} holds on the whole grid: the {word} {self.name} in the range is "
                  f"{order[0]}; no counterexample beyond it within the range")
            self.witness(order[0])
            return EXIT_OK
        print(f"{self.prop} is violated on the whole grid of {self.name}: no value in the range")
        self.witness(order[-1])
        return EXIT_VIOLATED

    def bisect(self, bad: int, good: int) -> int:
        """Between adjacent grid values bad (violated) and good (holds); assumes monotone
        between them, which the two boundary checks below then pin."""
        while abs(good - bad) > 1:
            mid = (bad + good) // 2
            if holds(self.check(mid)):
                good = mid
            else:
                bad = mid
        word = "largest" if self.largest else "smallest"
        print(f"{word} {self.name} for which {self.prop} holds: {good}")
        print("  (bisection between grid values; monotone on the grid, not checked at every "
              "value between)")
        self.witness(good)
        self.witness(bad)
        return EXIT_OK

    def witness(self, value: int) -> None:
        v = self.verdict[value]
        kind = {"proved": "proof", "violated": "replayed counterexample"}.get(
            v["status"], "bounded check, not a proof")
        print(f"at {self.name}={value}: {v['text']} [{kind}]")
        if v.get("trace"):
            print("    " + v["trace"].replace("\n", "\n    "))


__all__ = ["cmd_synthesize", "grid_values", "Search"]
