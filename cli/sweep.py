"""`promisecheck sweep` and `promisecheck synthesize`: properties over a grid of scenario
parameters, and the smallest (or largest) value for which a property holds (docs/sweeps.md).

Every point is an independent job (proofs/jobs.py) run in this process, on a local process
pool (--workers) or on a Dask cluster (--cluster); results are the same either way.
"""
from __future__ import annotations

import argparse
import itertools
import json
import sys
from pathlib import Path
from typing import Sequence

from promisecheck.model.errors import InputError
from promisecheck.proofs.jobs import ENGINES, Job, run_jobs

CLI = "command line"
EXIT_OK, EXIT_VIOLATED, EXIT_UNKNOWN = 0, 1, 2
SHORT = {"proved": "proved", "no counterexample up to depth": "ok-to-depth",
         "violated": "VIOLATED", "unknown": "unknown"}


# ------------------------------------------------------------------------------------ input
def parse_range(text: str, option: str) -> list[int]:
    """LO..HI[:STEP] (or one integer) as the list of its values."""
    body, _, step_text = text.partition(":")
    lo_text, dots, hi_text = body.partition("..")
    try:
        lo = int(lo_text)
        hi = int(hi_text) if dots else lo
        step = int(step_text) if step_text else 1
    except ValueError:
        raise InputError(f"{option}: expected LO..HI[:STEP] with integers, got '{text}'",
                         source=CLI) from None
    if step < 1 or hi < lo or lo < 0:
        raise InputError(f"{option}: expected 0 <= LO <= HI and STEP >= 1, got '{text}'",
                         source=CLI)
    return list(range(lo, hi + 1, step))


def parse_param(text: str) -> tuple[str, list[int]]:
    name, eq, rng = text.partition("=")
    if not eq or not name:
        raise InputError(f"--param: expected NAME=LO..HI[:STEP], got '{text}'", source=CLI)
    return name.strip(), parse_range(rng, f"--param {name}")


def _xenonite_args(args: argparse.Namespace) -> tuple[tuple[str, object], ...]:
    from promisecheck.cli.main import XENONITE_DEFAULTS
    given = {k: getattr(args, k, None) for k in XENONITE_DEFAULTS}
    if args.scenario != "xenonite":
        bad = [f"--{k}" for k, v in given.items() if v is not None]
        if bad:
            raise InputError(f"{', '.join(bad)}: xenonite only; '{args.scenario}' is a "
                             "catalogue scenario", source=CLI)
        return ()
    return tuple((k, v if v is not None else XENONITE_DEFAULTS[k]) for k, v in given.items())


def _properties(names: Sequence[str]) -> tuple[str, ...]:
    from promisecheck.properties.claims import PROPERTIES, is_property
    for p in names:
        if not is_property(p):
            raise InputError(f"--property: unknown property '{p}'; expected one of: "
                             f"{', '.join(PROPERTIES)}, or a promise claim scoped to a goal "
                             "class: promises_kept[CLASS:i], promises_kept[CLASS]", source=CLI)
    return tuple(dict.fromkeys(names))


def _check_scopes(job: Job) -> None:
    """A scoped promise claim must name a class and promise of the scenario (its first point)."""
    from promisecheck.proofs.jobs import build
    from promisecheck.properties.claims import scope_error, scope_of
    if any(scope_of(p) for p in job.properties):
        scn = build(job)
        for p in job.properties:
            if scope_error(p, scn):
                raise InputError(f"--property: {scope_error(p, scn)}", source=CLI)


def _default_depth(args: argparse.Namespace) -> int:
    if args.depth is not None:
        return args.depth
    if args.scenario == "xenonite":
        return 2
    from promisecheck.scenarios.catalogue import entry
    return entry(args.scenario).depth


def make_jobs(args: argparse.Namespace, grid: list[tuple[str, list[int]]]) -> list[Job]:
    """One job per point of the grid, every name and point checked first (bad input: exit 3)."""
    from promisecheck.proofs.parameters import apply_params, base_spec, check_names
    xa = _xenonite_args(args)
    names = [n for n, _ in grid]
    if len(set(names)) != len(names):
        raise InputError(f"--param: a parameter is given twice: {', '.join(names)}", source=CLI)
    check_names(base_spec(args.scenario, dict(xa), {}), args.scenario == "xenonite", names)
    props, depth = _properties(args.property), _default_depth(args)
    jobs = []
    for values in itertools.product(*(vs for _, vs in grid)):
        point = tuple(zip(names, values))
        apply_params(base_spec(args.scenario, dict(xa), dict(point)), dict(point))
        jobs.append(Job(args.scenario, xa, point, props, depth, args.engine, args.budget))
    if jobs:
        _check_scopes(jobs[0])
    return jobs


# ------------------------------------------------------------------------------------ results file
def open_results(path: str, resume: bool, jobs: list[Job]) -> dict[str, dict]:
    """The records already in `path` (with --resume), checked against this sweep's setup; a
    file is never overwritten without --resume, and a half-written last line is dropped."""
    out = Path(path)
    if out.is_dir() or not out.parent.is_dir():
        raise InputError(f"--out: expected a file in an existing folder, got '{path}'", source=path)
    if not out.exists():
        out.touch()
        return {}
    if not resume:
        raise InputError("--out: the file exists; pass --resume to continue that sweep "
                         "(nothing is overwritten)", source=path)
    return _read_done(out, jobs[0].setup() if jobs else {})


def _read_done(out: Path, setup: dict) -> dict[str, dict]:
    text = out.read_text()
    lines = text.split("\n")
    if lines and lines[-1]:          # interrupted in the middle of a line: drop that line
        out.write_text("\n".join(lines[:-1]) + ("\n" if len(lines) > 1 else ""))
        lines = lines[:-1]
    done: dict[str, dict] = {}
    for i, line in enumerate(lines, 1):
        if not line.strip():
            continue
        try:
            rec = json.loads(line)
            same = {k: rec[k] for k in setup} == setup
            key = rec["key"]
        except (ValueError, KeyError, TypeError):
            raise InputError(f"--resume: line {i} is not a sweep record", source=str(out)) from None
        if not same:
            raise InputError(f"--resume: line {i} is from a different sweep (scenario, "
                             "properties, depth or engine differ)", source=str(out))
        done[key] = rec
    return done


# ------------------------------------------------------------------------------------ sweep
def cmd_sweep(args: argparse.Namespace) -> int:
    grid = [parse_param(p) for p in args.param]
    jobs = make_jobs(args, grid)
    plot = _plot_path(args.plot)
    done = open_results(args.out, args.resume, jobs) if args.out else {}
    todo = [j for j in jobs if j.key() not in done]
    if done:
        print(f"resuming: {len(jobs) - len(todo)} of {len(jobs)} points already in {args.out}",
              file=sys.stderr)
    new = run_jobs(todo, args.workers, args.cluster, _writer(args.out, len(todo)))
    by_key = {**done, **{r["key"]: r for r in new}}
    records = [by_key[j.key()] for j in jobs]
    print_table(records, list(jobs[0].properties))
    if plot is not None:
        from promisecheck.cli.sweep_plot import draw_sweep
        print(f"picture written to {draw_sweep(records, list(jobs[0].properties), plot)}")
    return _exit_code(records)


def _plot_path(path: str | None) -> Path | None:
    if path is None:
        return None
    from promisecheck.cli.report import output_file
    return output_file(path, "--plot", ".png")


def _writer(path: str | None, total: int):
    """on_done: append the record to the results file at once, and report progress."""
    count = [0]

    def on_done(rec: dict) -> None:
        count[0] += 1
        if path:
            with open(path, "a") as f:
                f.write(json.dumps(rec) + "\n")
                f.flush()
        summary = ", ".join(f"{p} {SHORT[v['status']]}" for p, v in rec["verdicts"].items())
        print(f"[{count[0]}/{total}] {_point_text(rec)}: {summary} ({rec['seconds']:.1f} s)",
              file=sys.stderr, flush=True)
    return on_done


def _point_text(rec: dict) -> str:
    return " ".join(f"{k}={v}" for k, v in rec["point"].items())


def print_table(records: list[dict], props: list[str]) -> None:
    head = ["point"] + props + ["seconds"]
    rows = [[_point_text(r)] + [_cell(r["verdicts"][p]) for p in props] + [f"{r['seconds']:.1f}"]
            for r in records]
    widths = [max(len(x) for x in col) for col in zip(head, *rows)]
    for row in [head] + rows:
        print("  ".join(x.ljust(w) for x, w in zip(row, widths)).rstrip())


def _cell(v: dict) -> str:
    if v["status"] == "no counterexample up to depth":
        return f"ok-to-depth {v['depth']}"
    if v["status"] == "violated":
        return f"VIOLATED@{v['depth']}"
    return SHORT[v["status"]]


def _exit_code(records: list[dict]) -> int:
    statuses = [v["status"] for r in records for v in r["verdicts"].values()]
    if "violated" in statuses:
        return EXIT_VIOLATED
    return EXIT_UNKNOWN if "unknown" in statuses else EXIT_OK


# ------------------------------------------------------------------------------------ parsers
def register(sub) -> None:
    """Add the `sweep` and `synthesize` subcommands to the command line's subparsers."""
    from promisecheck.cli.synthesize import cmd_synthesize
    p = sub.add_parser("sweep", help="every property at every point of a parameter grid")
    _scenario_args(p)
    p.add_argument("--param", action="append", required=True, metavar="NAME=LO..HI[:STEP]",
                   help="a parameter and its values (repeat for a grid)")
    p.add_argument("--out", default=None, help="results file (JSONL), written point by point")
    p.add_argument("--resume", action="store_true", help="skip the points already in --out")
    p.add_argument("--plot", default=None, help="draw verdicts and seconds per point to FILE.png")
    p.set_defaults(func=cmd_sweep)
    q = sub.add_parser("synthesize", help="the smallest (or largest) value for which P holds")
    _scenario_args(q)
    q.add_argument("--param", required=True, metavar="NAME", help="the parameter to search")
    q.add_argument("--range", default=None, metavar="LO..HI",
                   help="values to search (default 0..40)")
    q.add_argument("--largest", action="store_true", help="the largest value instead")
    q.add_argument("--grid", type=_at_least(2), default=6,
                   help="grid points checked for monotonicity")
    q.set_defaults(func=cmd_synthesize)


def _at_least(low: int):
    """An argparse type: an integer >= low."""
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer, got '{text[:40]}'") from None
        if value < low:
            raise argparse.ArgumentTypeError(f"expected an integer >= {low}, got {value}")
        return value
    parse.__name__ = "integer"
    return parse


def _positive(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected seconds, got '{text[:40]}'") from None
    if not 0 < value < float("inf"):
        raise argparse.ArgumentTypeError(f"expected a finite number of seconds > 0, got {text}")
    return value


def _scenario_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", help="xenonite, or a catalogue scenario (promisecheck catalogue)")
    p.add_argument("--configuration", default=None, choices=("apr2022", "dec2021"))
    p.add_argument("--robots", type=int, default=None, help="xenonite only (default 3)")
    p.add_argument("--containers", type=int, default=None, help="xenonite only (default 5)")
    p.add_argument("--property", action="append", required=True, help="a property (repeatable)")
    p.add_argument("--depth", type=_at_least(0), default=None,
                   help="BMC depth, or max k of kind (default: the catalogue entry's; xenonite 2)")
    p.add_argument("--engine", choices=ENGINES, default="bmc")
    p.add_argument("--budget", type=_positive, default=None,
                   help="seconds per point (default none)")
    p.add_argument("--workers", type=_at_least(1), default=1, help="local processes (default 1)")
    p.add_argument("--cluster", default=None, metavar="ADDRESS",
                   help="a Dask scheduler, e.g. tcp://host:8786 (needs the [cluster] extra)")


__all__ = ["register", "cmd_sweep", "parse_range", "parse_param", "make_jobs", "print_table",
           "open_results"]
