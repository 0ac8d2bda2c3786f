"""The `promisecheck` command line: simulate, check, replay, formula, pddl, catalogue, finding.

Exit codes (README.md, "Exit codes"): 0 every property holds up to the depth / the command
did its job, 1 a property is violated, 2 unknown (also when interrupted, or a run stopped by
a limit), 3 bad input, 4 (replay) the trace is rejected: it does not replay from the
scenario's initial state, a state differs, or its recorded violation is not re-derived by
the claims.  Errors are one line naming the file or option, the line and what was expected.
"""
from __future__ import annotations

import argparse
import contextlib
import ctypes
import gzip
import json
import math
import statistics
import sys
import time
import zlib
from pathlib import Path
from typing import Callable, Sequence

from promisecheck.cli.report import (
    Outputs,
    Shown,
    checked_outputs,
    output_file,
    output_folder,
    quiet_stdout,
    report_violation,
)
from promisecheck.cli.sweep import register as register_sweep
from promisecheck.model.errors import InputError, PromisecheckError
from promisecheck.model.scenario import Scenario
from promisecheck.model.simulate import DEFAULT_MAX_STEPS, SCHEDULERS
from promisecheck.proofs.bmc import SOLVERS
from promisecheck.proofs.explicit import (
    CERTIFY_MAX_STATES,
    DEFAULT_MAX_STATES,
    RELATIVE_DEPTH,
    TIME_BASES,
)
from promisecheck.proofs.swarm import DEFAULT_K as SWARM_K
from promisecheck.proofs.swarm import DEFAULT_STARTS as SWARM_STARTS

EXIT_OK, EXIT_VIOLATED, EXIT_UNKNOWN, EXIT_INPUT = 0, 1, 2, 3
MAX_DEPTH = 100_000
"""The deepest `check --depth`: beyond it the engines' per-depth records would not fit in
memory, and no run could reach it anyway."""
XENONITE_DEFAULTS = {"configuration": "apr2022", "robots": 3, "containers": 5}
CLI = "command line"


# ------------------------------------------------------------------------------------ arguments
def _integer(low: int = 0, high: int | None = None) -> Callable[[str], int]:
    """An argparse type: an integer in low..high (high None: no upper bound)."""
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer, got '{text[:40]}'") from None
        if value < low or (high is not None and value > high):
            upto = f"..{high}" if high is not None else " or more"
            raise argparse.ArgumentTypeError(f"expected an integer {low}{upto}, got {value}")
        return value
    parse.__name__ = "integer"
    return parse


def _seconds(text: str) -> float:
    """An argparse type: a finite, positive number of seconds."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number of seconds, got '{text[:40]}'") \
            from None
    if not math.isfinite(value) or value <= 0:
        raise argparse.ArgumentTypeError(f"expected a finite number of seconds > 0, got {text}")
    return value


def _width(names) -> int:
    """The name column of a verdict table: 28, or wider for a long (scoped) property name."""
    return max([28] + [len(n) + 1 for n in names])


def _refuse_unless(ok: bool, message: str) -> None:
    if not ok:
        raise InputError(message, source=CLI)


def _scenario(args: argparse.Namespace, promises: bool = True) -> Scenario:
    """xenonite (with --configuration/--robots/--containers) or a catalogue entry."""
    from dataclasses import replace

    from promisecheck.model.scenario import compile_scenario
    from promisecheck.scenarios.catalogue import entry
    from promisecheck.scenarios.resolve import resolve_spec
    from promisecheck.scenarios.xenonite import xenonite_spec
    spec = resolve_spec(args, promises)   # a scenario file, or None for a built-in name
    if spec is not None:
        opts = spec.options
    elif args.scenario == "xenonite":
        given = {k: getattr(args, k, None) for k in XENONITE_DEFAULTS}
        sizes = {k: v if v is not None else XENONITE_DEFAULTS[k] for k, v in given.items()}
        spec = xenonite_spec(sizes["configuration"], sizes["robots"], sizes["containers"],
                             promises)
        opts = spec.options
    else:
        spec = entry(args.scenario).scenario().spec
        opts = spec.options
    timeout = getattr(args, "pending_timeout", None)
    if getattr(args, "no_timeouts", False):
        opts = replace(opts, pending_timeout=None)
    elif timeout is not None:
        if timeout < 0:
            raise InputError(f"--pending-timeout must be >= 0 seconds, got {timeout}", source=CLI)
        opts = replace(opts, pending_timeout=timeout)
    if getattr(args, "semantics", None):
        opts = replace(opts, semantics=args.semantics)
    if getattr(args, "locks", None):
        opts = replace(opts, locks=args.locks)
    if getattr(args, "til_planning", False):
        opts = replace(opts, til_planning=True)
    if getattr(args, "latency", None) is not None:
        opts = replace(opts, latency=args.latency)
    if getattr(args, "may_stall", None):
        spec = _with_stalls(spec, args.may_stall)
    return compile_scenario(replace(spec, options=opts))


def _command_scenario(args: argparse.Namespace, promises: bool = True) -> Scenario:
    """The scenario a command names; xenonite's size options are refused for a catalogue
    scenario, which has its own agents and goals (they would be ignored)."""
    from promisecheck.scenarios.resolve import declared_parameters, is_scenario_file
    if args.scenario != "xenonite":
        declared = declared_parameters(args.scenario) if is_scenario_file(args.scenario) else ()
        given = [f"--{k}" for k in XENONITE_DEFAULTS
                 if getattr(args, k, None) is not None and k not in declared]
        verb = "applies" if len(given) == 1 else "apply"
        what = ("a scenario file that does not declare it" if declared or is_scenario_file(args.scenario)
                else "a catalogue scenario with its own agents and goals")
        _refuse_unless(not given, f"{', '.join(given)} {verb} to xenonite only; "
                                  f"'{args.scenario}' is {what}")
    return _scenario(args, promises)


def _add_scenario_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", help="a scenario file (FILE.cx), xenonite, or a catalogue "
                   "scenario (promisecheck catalogue)")
    p.add_argument("--configuration", default=None, choices=("apr2022", "dec2021"),
                   help="xenonite, or a file that declares it (default apr2022)")
    p.add_argument("--robots", type=int, default=None,
                   help="xenonite, or a file that declares it (default 3)")
    p.add_argument("--containers", type=int, default=None,
                   help="xenonite, or a file that declares it (default 5)")
    p.add_argument("--semantics", choices=("cx", "paper"), default=None,
                   help="named semantics (default: cx, what the CX code does)")
    p.add_argument("--locks", choices=("per-mutex", "atomic"), default=None,
                   help="lock protocol: per-mutex (the CX: one request per mutex, all released "
                        "on a rejection) or atomic (all of a goal's mutexes at once, the older "
                        "abstraction); default: the scenario's (per-mutex for built-ins)")
    p.add_argument("--til-planning", action="store_true", default=None,
                   help="a plan that another promise's timed initial literal breaks fails "
                   "planning (docs/cx.md §9.3)")
    p.add_argument("--latency", type=_integer(0), default=None, metavar="SECONDS",
                   help="lock answers, plans and promise replication may arrive up to this "
                        "many seconds late (default: the scenario's, 0 for built-ins)")


# ------------------------------------------------------------------------------------ simulate
def cmd_simulate(args: argparse.Namespace) -> int:
    from promisecheck.model.simulate import STOPPED_BY_LIMIT
    _refuse_unless(args.planner_timeout is None or args.planner,
                   "--planner-timeout applies only with --planner")
    timelines = _simulate_timelines(args)
    results, runs = {}, {}
    for label, promises in (("with_promises", True), ("without_promises", False)):
        from promisecheck.scenarios.resolve import is_scenario_file
        if args.scenario != "xenonite" and not is_scenario_file(args.scenario) and not promises:
            continue
        results[label], runs[label] = _simulate_one(args, _command_scenario(args, promises))
    if "without_promises" in results:
        a, b = results["with_promises"]["makespan"], results["without_promises"]["makespan"]
        results["ratio_with_over_without"] = round(a / b, 4) if a and b else None
    _draw_runs(runs, timelines, results)
    _print_simulation(args, results)
    stopped = [(label, run) for label, run in runs.items() if run.status in STOPPED_BY_LIMIT]
    for label, run in stopped:
        limit = f"--max-steps {args.max_steps}" if run.status == "step bound" \
            else f"--budget {args.budget:g} s"
        print(f"promisecheck: simulate ({label.replace('_', ' ')}): stopped by {limit} after "
              f"{len(run.steps)} steps at t={run.final.now}; the makespan is unknown",
              file=sys.stderr)
    return EXIT_UNKNOWN if stopped else EXIT_OK


def _simulate_timelines(args: argparse.Namespace) -> dict[str, Outputs]:
    """The timeline file of each run (with promises: the given name), checked now."""
    if not args.timeline:
        return {}
    base = output_file(args.timeline, "--timeline", ".png")
    paths = {"with_promises": base}
    if args.scenario == "xenonite":
        other = base.with_name(base.stem + "-without-promises.png")
        paths["without_promises"] = output_file(str(other), "--timeline", ".png")
    return {label: Outputs(timeline=path) for label, path in paths.items()}


def _simulate_one(args: argparse.Namespace, scn: Scenario):
    """One seeded run and its summary (with the planner's, when one expands the goals)."""
    from promisecheck.model.simulate import simulate, summary
    record: list[dict] = []
    stepper, expander = _stepper(args, record)
    t0 = time.monotonic()
    try:
        run = simulate(scn, args.seed, stepper=stepper, scheduler=args.scheduler,
                       max_steps=args.max_steps, budget=args.budget)
    finally:
        if expander is not None:
            expander.close()
    res = summary(run)
    res["seconds"] = round(time.monotonic() - t0, 2)
    if expander is not None:
        res["planning"] = planning_summary(record, args.planner)
    return res, run


def _draw_runs(runs: dict, timelines: dict[str, Outputs], results: dict) -> None:
    from promisecheck.cli.timeline import draw_timeline
    for label, outputs in timelines.items():
        results[label]["timeline"] = str(draw_timeline(runs[label], outputs.timeline))


def _print_simulation(args: argparse.Namespace, results: dict) -> None:
    if args.json:
        print(json.dumps(results, indent=1))
        return
    for label in ("with_promises", "without_promises"):
        if label in results:
            r = results[label]
            print(f"{label.replace('_', ' '):<17} makespan {r['makespan']} s  ({r['status']}, "
                  f"{r['goals']} goals, {r['promise_based']} from promises, {r['steps']} steps)")
            if "planning" in r:
                print(_planning_line(r["planning"]))
    if results.get("ratio_with_over_without"):
        print(f"ratio with/without: {results['ratio_with_over_without']}")


def _planning_line(p: dict) -> str:
    sec = {k: "-" if p[k] is None else f"{p[k]:.3f} s" for k in ("median_s", "max_s", "max_planned_s")}
    return (f"  planning ({p['planner']}): {p['calls']} planner calls, median {sec['median_s']}, "
            f"max {sec['max_s']} per call (max {sec['max_planned_s']} of those "
            f"that found a plan); outcomes {p['outcomes']}; "
            f"{p['library_calls']} fixed plans from the library")


def _stepper(args: argparse.Namespace, record: list[dict]):
    """apply_step, with goals expanded by the planner when --planner is given."""
    from functools import partial

    from promisecheck.model.executive import apply_step
    if not args.planner:
        return apply_step, None
    from promisecheck.planning.expander import make_expander
    timeout = 20.0 if args.planner_timeout is None else args.planner_timeout
    expander = make_expander(args.planner, timeout=timeout, record=record)
    return partial(apply_step, expander=expander), expander


def planning_summary(record: list[dict], planner: str) -> dict:
    """Planning time per planner call (fixed library plans, e.g. START-MACHINE, excluded)."""
    calls = [r for r in record if r["planner"] != "plan-library"]
    secs = sorted(r["seconds"] for r in calls)
    outcomes: dict[str, int] = {}
    for r in calls:
        outcomes[r["status"]] = outcomes.get(r["status"], 0) + 1
    planned = sorted(r["seconds"] for r in calls if r["status"] == "plan")
    return {"planner": planner, "calls": len(secs),
            "median_s": round(statistics.median(secs), 4) if secs else None,
            "max_s": round(secs[-1], 4) if secs else None,
            "max_planned_s": round(planned[-1], 4) if planned else None, "outcomes": outcomes,
            "library_calls": len(record) - len(calls)}


# ------------------------------------------------------------------------------------ check
def cmd_check(args: argparse.Namespace) -> int:
    from promisecheck.proofs.bmc import UNKNOWN, VIOLATED
    from promisecheck.properties.claims import PROPERTIES, is_property, scope_error
    from promisecheck.properties.liveness import LIVENESS_PROPERTIES
    known = PROPERTIES + LIVENESS_PROPERTIES
    props = tuple(dict.fromkeys(args.property)) if args.property else PROPERTIES
    for p in props:
        _refuse_unless(p in known or is_property(p),
                       f"unknown property '{p}'; expected one of {', '.join(known)}, or a promise "
                       "claim scoped to a goal class: promises_kept[CLASS:i], promises_kept[CLASS]")
    _check_engine_options(args)
    _refuse_unless(args.reduction == "none" or not any(p in LIVENESS_PROPERTIES for p in props),
                   "--reduction sleep is sound for the seven safety properties only; the "
                   f"liveness properties ({', '.join(LIVENESS_PROPERTIES)}) are searched in full")
    _refuse_unless(args.time_base == "absolute" or not any(p in LIVENESS_PROPERTIES for p in props),
                   "--time relative applies to the safety properties; the liveness search "
                   "always compares times relative to now (model/abstraction.py)")
    _refuse_unless(args.liveness == "explicit" or any(p in LIVENESS_PROPERTIES for p in props),
                   "--liveness applies to the liveness properties only "
                   f"({', '.join(LIVENESS_PROPERTIES)})")
    if args.certificates is not None:      # refused before the run, not after it
        taken = [str(_cert_path(args, p)) for p in props if _cert_path(args, p).exists()]
        _refuse_unless(not taken, f"--certificates {args.certificates}: {taken[0] if taken else ''} "
                       "exists; refusing to overwrite it (choose another folder or move it)")
    outputs = checked_outputs(args.trace, args.timeline)
    started = time.monotonic()
    scn = _command_scenario(args)
    spent = time.monotonic() - started
    if spent >= 1.0:   # a long compile is reported (small scenarios keep stderr quiet)
        print(f"compiled {args.scenario} in {spent:.1f} s: {len(scn.slots)} goals over "
              f"{len(scn.agents)} agents", file=sys.stderr, flush=True)
    if args.budget is not None:   # the budget covers compiling the scenario too
        if spent >= args.budget:
            print(f"\n{scn.name}  (engine {args.engine})")
            for p in props:
                print(f"  {p:<{_width(props)}} unknown, no depth checked: time budget of {args.budget:g} s "
                      "ran out while compiling the scenario")
            return EXIT_UNKNOWN
        args.budget -= spent
    wrong = next((e for e in map(lambda p: scope_error(p, scn), props) if e), None)
    _refuse_unless(wrong is None, str(wrong))
    safety = tuple(p for p in props if is_property(p))
    verdicts = _run_engine(args, scn, safety) if safety else {}
    verdicts.update(_run_liveness(args, scn, tuple(p for p in props if not is_property(p))))
    certs = _write_certificates(args, scn, verdicts)
    if certs:
        from promisecheck.proofs.certificate import describe_invariant
        from promisecheck.proofs.system import ScenarioSystem
    if args.json:
        _print_json(args, scn, props, verdicts, certs)
    else:
        late = f", latency {scn.options.latency} s" if scn.options.latency else ""
        late += f", reduction {args.reduction}" if args.reduction != "none" else ""
        print(f"\n{scn.name}  (engine {args.engine}, semantics {scn.options.semantics}, pending "
              f"timeout {_timeout_text(scn)}{late})")
        for p in props:
            print(f"  {p:<{_width(props)}} {verdicts[p].describe()}")
        for p, path in certs.items():
            cert = verdicts[p].certificate
            if not hasattr(cert, "invariant"):      # the explicit search's closed set
                print(f"certificate of {p} written to {path}: {cert.readable()[0]}")
                continue
            print(f"certificate of {p} written to {path}; its invariant, shortest conjuncts first:")
            for line in describe_invariant(ScenarioSystem(scn), cert.invariant, 8):
                print(f"    {line[:150]}")
    violated = [v for v in verdicts.values() if v.status == VIOLATED]
    if not violated:
        for line in outputs.not_written():
            print(line)
        return EXIT_UNKNOWN if any(v.status == UNKNOWN for v in verdicts.values()) else EXIT_OK
    v = violated[0]
    # With --json, stdout is one JSON object per line; the readable trace goes to stderr.
    with contextlib.redirect_stdout(sys.stderr) if args.json else contextlib.nullcontext():
        print("\ncounterexample (replayed on the executive):")
        shown = Shown(scn, v.trace.states, v.trace.steps, v.property, v.reason, v.trace.loop)
        report_violation(shown, outputs, _scenario_args(args), wait_for=True)
    return EXIT_VIOLATED


def _run_liveness(args: argparse.Namespace, scn: Scenario, props: tuple[str, ...]) -> dict:
    """Liveness properties, whatever the engine: the explicit search for fair lassos over
    abstract time (proofs/lasso.py), or with `--liveness bmc` BMC for lassos of at most
    --depth steps (proofs/bmc_lasso.py)."""
    if not props:
        return {}
    if args.liveness == "bmc":
        from promisecheck.proofs.bmc_lasso import check_liveness_bmc
        print(f"liveness ({', '.join(props)}): BMC for fair lassos of at most {args.depth} steps",
              file=sys.stderr, flush=True)

        def progress(pr) -> None:
            if pr.depth >= 0:
                print(f"lasso depth {pr.depth:>3}  {pr.seconds:7.1f} s  open: "
                      f"{', '.join(pr.open) or '-'}", file=sys.stderr, flush=True)
        return check_liveness_bmc(scn, props, args.depth, args.budget, progress)
    if args.liveness == "swarm":
        from promisecheck.proofs.swarm_lasso import swarm_liveness
        print(f"liveness ({', '.join(props)}): fair lassos on simulated missions (sampled)",
              file=sys.stderr, flush=True)

        def mission(pr) -> None:
            print(f"mission {pr.mission.describe()}: {pr.steps} steps, {pr.status}  "
                  f"{pr.seconds:7.1f} s  {pr.cycles} cycles closed  open: "
                  f"{', '.join(pr.open) or '-'}", file=sys.stderr, flush=True)
        return swarm_liveness(scn, props, args.budget, max_missions=args.missions,
                              progress=mission)
    from promisecheck.proofs.lasso import check_liveness
    print(f"liveness ({', '.join(props)}): explicit search for fair lassos in abstract time",
          file=sys.stderr, flush=True)
    limit = DEFAULT_MAX_STATES if args.max_states is None else args.max_states
    return check_liveness(scn, props, max_states=limit, budget=args.budget)


def _timeout_text(scn: Scenario) -> str:
    t = scn.options.pending_timeout
    return "none" if t is None else str(t)


def _cert_path(args: argparse.Namespace, name: str) -> Path:
    """Where `--certificates DIR` puts the certificate of property `name`."""
    return Path(args.certificates) / f"{name}.cert.json"


def _write_certificates(args: argparse.Namespace, scn: Scenario, verdicts: dict) -> dict[str, str]:
    """Each proved property's certificate, as DIR/PROPERTY.cert.json (never overwriting)."""
    if args.certificates is None:
        return {}
    from promisecheck.proofs.certificate import write_certificate
    from promisecheck.proofs.closed_set import ClosedSetCertificate, write_closed_set
    from promisecheck.proofs.system import ScenarioSystem
    out = {}
    for name, v in verdicts.items():
        path = _cert_path(args, name)
        if isinstance(v.certificate, ClosedSetCertificate):
            out[name] = str(write_closed_set(path, v.certificate, name, _scenario_args(args)))
        elif v.certificate is not None:
            out[name] = str(write_certificate(path, v.certificate, ScenarioSystem(scn),
                                              _scenario_args(args)))
        elif str(v.status) == "proved":
            print(f"no certificate file for {name}: its proof carries no certificate",
                  file=sys.stderr, flush=True)
    return out


def _print_json(args: argparse.Namespace, scn: Scenario, props: tuple[str, ...], verdicts: dict,
                certs: dict[str, str]) -> None:
    """One JSON object per line and property: what a CI job needs to decide."""
    for p in props:
        v = verdicts[p]
        print(json.dumps({"scenario": scn.name, "property": p, "verdict": str(v.status),
                          "depth": v.depth, "reason": v.reason, "engine": args.engine,
                          "seconds": round(v.seconds, 3), "certificate": certs.get(p),
                          "trace": args.trace if v.trace is not None else None}))


def _check_engine_options(args: argparse.Namespace) -> None:
    """Options of the other engine are refused rather than silently ignored."""
    if args.engine not in ("bmc", "auto"):
        _refuse_unless(args.solver is None,
                       f"--solver applies to --engine bmc or auto only, not {args.engine}")
    if args.engine != "swarm":
        _refuse_unless(args.starts_per_mission is None,
                       "--starts-per-mission applies to --engine swarm only")
        _refuse_unless(args.missions is None or args.liveness == "swarm",
                       "--missions applies to --engine swarm or --liveness swarm only")
    if args.depth is None:
        args.depth = (SWARM_K if args.engine == "swarm"
                      else RELATIVE_DEPTH if args.time_base == "relative" else 30)
    if args.engine != "bfs":
        _refuse_unless(args.max_states is None,
                       f"--max-states applies to --engine bfs only ({args.engine} stores no states)")
        _refuse_unless(args.certify_max_states is None,
                       f"--certify-max-states applies to --engine bfs only, not {args.engine}")
        _refuse_unless(args.workers is None,
                       f"--workers applies to --engine bfs only, not {args.engine}")
        _refuse_unless(args.reduction == "none",
                       f"--reduction applies to --engine bfs only, not {args.engine}")
        _refuse_unless(args.time_base == "absolute",
                       f"--time applies to --engine bfs only, not {args.engine}")
    _refuse_unless(not args.horizon or args.engine in ("kind", "pdr"),
                   f"--horizon applies to --engine kind or pdr only, not {args.engine}")
    if args.engine not in ("kind", "pdr", "auto", "bfs"):
        _refuse_unless(args.certificates is None,
                       "--certificates applies to --engine kind, pdr, bfs or auto (the engines "
                       "that prove)")
    if args.certificates is not None:
        _refuse_unless(Path(args.certificates).is_dir(),
                       f"--certificates {args.certificates}: not an existing folder")


def _run_engine(args: argparse.Namespace, scn: Scenario, props: tuple[str, ...]) -> dict:
    """bmc (symbolic, bounded) or bfs (explicit states, for small scenarios), with a progress
    line per depth on stderr."""
    if args.engine == "auto":
        from promisecheck.proofs.portfolio import portfolio

        def decided(pr) -> None:
            print(f"decided {len(props) - len(pr.open)}/{len(props)}  {pr.seconds:7.1f} s  "
                  f"open: {', '.join(pr.open) or '-'}", file=sys.stderr, flush=True)
        return portfolio(scn, props, args.depth, args.budget, "pdr", decided, args.solver)
    if args.engine in ("kind", "pdr"):
        from promisecheck.proofs.unbounded import prove

        def proving(pr) -> None:
            print(f"proved/decided {len(props) - len(pr.open)}/{len(props)}  {pr.seconds:7.1f} s  "
                  f"open: {', '.join(pr.open) or '-'}", file=sys.stderr, flush=True)
        return prove(scn, props, args.engine, max_k=max(1, args.depth), budget=args.budget,
                     progress=proving, horizon=args.horizon)
    if args.engine == "bfs":
        from promisecheck.proofs.explicit import check_explicit

        def states(pr) -> None:
            if hasattr(pr, "done"):     # CertifyProgress
                print(f"certifying ({pr.solver}) {pr.done}/{pr.states} states  {pr.seconds:7.1f} s",
                      file=sys.stderr, flush=True)
                return
            print(f"depth {pr.depth:>3}  {pr.seconds:7.1f} s  {pr.states} states", file=sys.stderr,
                  flush=True)
        limit = DEFAULT_MAX_STATES if args.max_states is None else args.max_states
        certify = (CERTIFY_MAX_STATES if args.certify_max_states is None
                   else args.certify_max_states)
        found = check_explicit(scn, props, args.depth, budget=args.budget, progress=states,
                               max_states=limit, reduction=args.reduction,
                               time_base=args.time_base, certify_max_states=certify,
                               workers=args.workers or 1)
        return {v.property: v for v in found}
    if args.engine == "swarm":
        return _run_swarm(args, scn, props)
    from promisecheck.proofs.bmc import bmc

    def progress(pr) -> None:
        if pr.building:
            print(f"building    {pr.seconds:7.1f} s  {pr.building}", file=sys.stderr, flush=True)
            return
        print(f"depth {pr.depth:>3}  {pr.seconds:7.1f} s  open: {', '.join(pr.open) or '-'}",
              file=sys.stderr, flush=True)
    return bmc(scn, props, args.depth, args.budget, progress, solver=args.solver or SOLVERS[0])


def _run_swarm(args: argparse.Namespace, scn: Scenario, props: tuple[str, ...]) -> dict:
    """The swarm engine, with a progress line on stderr per mission and per start state."""
    from promisecheck.proofs.swarm import swarm

    def progress(pr) -> None:
        if getattr(pr, "building", ""):
            print(f"building    {pr.seconds:7.1f} s  {pr.building}", file=sys.stderr, flush=True)
            return
        if hasattr(pr, "coverage"):
            c = pr.coverage
            print(f"swarm {pr.seconds:7.1f} s  {c.missions} missions, {c.starts} starts, "
                  f"{c.distinct} states  {pr.event}", file=sys.stderr, flush=True)
    per = SWARM_STARTS if args.starts_per_mission is None else args.starts_per_mission
    return swarm(scn, props, args.depth, args.budget, progress, max_missions=args.missions,
                 starts_per_mission=per)


def _with_stalls(spec, robots: Sequence[str]):
    """The spec with each named robot (by name or index) allowed to stall."""
    from dataclasses import replace
    names = [a.name for a in spec.agents]
    chosen = set()
    for r in robots:
        if r.isdigit() and int(r) < len(names):
            chosen.add(int(r))
        elif r in names:
            chosen.add(names.index(r))
        else:
            raise InputError(f"--may-stall {r}: expected a robot's name ({', '.join(names)}) "
                             f"or index 0..{len(names) - 1}", source=CLI)
    agents = tuple(replace(a, may_stall=a.may_stall or i in chosen)
                   for i, a in enumerate(spec.agents))
    return replace(spec, agents=agents)


def _scenario_args(args: argparse.Namespace) -> dict:
    """What an ITF trace records to rebuild the scenario: xenonite's sizes as used (defaults
    filled in), none for a catalogue scenario; for a file, its path, parameters and hash."""
    from promisecheck.scenarios.resolve import file_meta
    xen = args.scenario == "xenonite"
    sizes = {k: (getattr(args, k, None) or v) if xen else None for k, v in XENONITE_DEFAULTS.items()}
    return {"scenario": args.scenario, **sizes,
            **{k: getattr(args, k, None) for k in ("semantics", "pending_timeout", "no_timeouts",
                                                    "latency", "locks")},
            **file_meta(args),
            **({"may_stall": list(args.may_stall)} if getattr(args, "may_stall", None) else {})}


# ------------------------------------------------------------------------------------ replay
EXIT_REJECTED = 4
"""`replay`: the trace file is well-formed but its story does not hold (see cmd_replay)."""


def cmd_replay(args: argparse.Namespace) -> int:
    """Rebuild the scenario the trace names, replay every step from its initial state,
    compare every state (0 included) with the file, and re-derive the violation with the
    claims.  0: all of it holds; 4: the trace is rejected (why on stderr); 3: malformed."""
    from promisecheck.proofs.trace import (
        format_trace,
        read_itf,
        rederive_lasso,
        rederive_violation,
        replay,
        step_from_itf,
    )
    src = args.file
    doc = read_itf(src)
    scn = _replay_scenario(doc["#meta"].get("scenario_args") or {}, src)
    from promisecheck.scenarios.resolve import changed_note
    note = changed_note(doc["#meta"].get("scenario_args") or {})
    if note:
        print(f"promisecheck: {src}: {note}", file=sys.stderr)
    states = doc["states"]
    if not states:
        print(f"promisecheck: trace rejected: {src}: it has no states; state 0 must be the "
              "scenario's initial state", file=sys.stderr)
        return EXIT_REJECTED
    steps = [step_from_itf(scn, st["action_taken"], f"states[{i}].action_taken", source=src)
             for i, st in enumerate(states[1:], start=1)]
    rep = replay(scn, steps, states)
    loop = doc.get("loop")
    if loop is not None and (type(loop) is not int or not 0 <= loop < len(states)):
        raise InputError(f"loop must be the index of a state (0..{len(states) - 1}), got {loop!r}",
                         source=src)
    recorded = doc["#meta"].get("violation")
    if rep.mismatch:
        derived, why = None, rep.mismatch
    elif loop is not None:
        derived, why = rederive_lasso(scn, recorded, rep.states, rep.steps, loop)
    else:
        derived, why = rederive_violation(scn, recorded, rep.states, rep.steps)
    print(format_trace(scn, rep.states, rep.steps, derived))
    if why:
        print(f"promisecheck: trace rejected: {src}: {why}", file=sys.stderr)
        return EXIT_REJECTED
    print("replayed: every state matches the trace"
          + ("; the violation is re-derived on the replayed states" if derived else "")
          + (f"; the lasso closes: the last state returns to state {loop}" if loop is not None else ""))
    return EXIT_OK


def _replay_scenario(sa: dict, src: str) -> Scenario:
    """The scenario a trace's `scenario_args` name (a finding's own, or as `check` builds it);
    an error in them names the trace file."""
    try:
        if sa.get("finding") is not None:
            from promisecheck.scenarios.findings import finding
            if not isinstance(sa["finding"], str):
                raise InputError(f"must be a finding's name, got {sa['finding']!r}")
            return finding(sa["finding"]).scenario()
        return _scenario(_replay_namespace(sa))
    except InputError as exc:
        raise InputError(f"#meta.scenario_args: {exc.bare_message}", source=src) from None


_REPLAY_ARGS: dict[str, tuple[type, ...]] = {
    "scenario": (str,), "configuration": (str,), "robots": (int,), "containers": (int,),
    "semantics": (str,), "pending_timeout": (int,), "no_timeouts": (bool,), "may_stall": (list,),
    "latency": (int,), "locks": (str,)}


def _replay_namespace(sa: dict) -> argparse.Namespace:
    """The scenario arguments an ITF trace recorded, checked as `check`'s parser would check
    them, as `check` would have parsed them (xenonite's sizes only for xenonite)."""
    for key, types in _REPLAY_ARGS.items():
        v = sa.get(key)
        if v is not None and (not isinstance(v, types) or (bool not in types and isinstance(v, bool))):
            raise InputError(f"{key} must be a {types[0].__name__}, got {v!r}")
    for key, choices in (("configuration", ("apr2022", "dec2021")), ("semantics", ("cx", "paper")),
                         ("locks", ("per-mutex", "atomic"))):
        if sa.get(key) is not None and sa[key] not in choices:
            raise InputError(f"{key} must be one of {', '.join(choices)}, got {sa[key]!r}")
    def given(key: str, default: object) -> object:
        return default if sa.get(key) is None else sa[key]
    from promisecheck.scenarios.resolve import is_scenario_file
    xen = given("scenario", "xenonite") == "xenonite" or is_scenario_file(sa.get("scenario_file"))
    return argparse.Namespace(scenario=sa.get("scenario_file") or given("scenario", "xenonite"),
                              configuration=given("configuration", "apr2022") if xen else None,
                              robots=given("robots", 3) if xen else None,
                              containers=given("containers", 5) if xen else None,
                              semantics=sa.get("semantics"), pending_timeout=sa.get("pending_timeout"),
                              no_timeouts=bool(sa.get("no_timeouts")), latency=sa.get("latency"),
                              locks=sa.get("locks"),
                              may_stall=[str(r) for r in sa.get("may_stall") or []])


# ------------------------------------------------------------------------------------ formula, pddl
def cmd_formula(args: argparse.Namespace) -> int:
    from promisecheck.cli.formula import answer_text, read_request
    text, source = read_request(args.file, sys.stdin)
    print(answer_text(text, source=source))
    return EXIT_OK


PDDL_FILES = ("domain.pddl", "problem.pddl")


def cmd_pddl(args: argparse.Namespace) -> int:
    from promisecheck.model.simulate import simulate
    from promisecheck.planning.expander import write_pddl
    folder = output_folder(args.out, "--out", PDDL_FILES, args.force)
    scn = _command_scenario(args)
    _refuse_unless(args.agent in scn.agents,
                   f"unknown agent '{args.agent}'; expected one of {', '.join(scn.agents)}")
    a = scn.agents.index(args.agent)
    names = {scn.slots[i].name: i for i in scn.agent_slots[a]}
    _refuse_unless(args.goal in names,
                   f"unknown goal '{args.goal}' for {args.agent}; e.g. {', '.join(list(names)[:4])}")
    run = simulate(scn, args.seed, time_bound=args.at)
    state = next((s for s in run.states if s.now >= args.at), run.final)
    _refuse_unless(state.now >= args.at or run.status == "time bound",
                   f"--at {args.at} is after the end of the seeded run ({run.status} at "
                   f"t={run.final.now}); expected 0..{run.final.now}")
    try:
        folder.mkdir(exist_ok=True)
        dom, prob = write_pddl(scn, state, a, names[args.goal], folder, overwrite=args.force)
    except OSError as exc:
        raise InputError(f"--out: cannot write: {exc.strerror or exc}", source=args.out) from None
    print(f"domain:  {dom}\nproblem: {prob}  (state of a seeded run at t={state.now})")
    return EXIT_OK


def cmd_catalogue(args: argparse.Namespace) -> int:
    from promisecheck.scenarios.catalogue import CATALOGUE
    for e in CATALOGUE:
        bad = [p for p, v in {**e.expected, **e.liveness}.items() if v == "violated"]
        print(f"{e.name:<34} depth {e.depth:>3}  expected violated: {', '.join(bad) or '-'}\n"
              f"{'':<36}{e.description}")
    from promisecheck.scenarios.findings import FINDINGS
    print("\nXenonite findings (simulated, replayed; `promisecheck finding NAME` shows the trace):")
    for f in FINDINGS:
        print(f"{f.name:<40} violated: {f.property}  ({f.configuration}, {f.robots} robots, "
              f"{f.containers} containers, seed {f.seed})\n{'':<36}{f.description}")
    return EXIT_OK


def cmd_finding(args: argparse.Namespace) -> int:
    """Reproduce a Xenonite finding: replay its trace, print it, optionally write ITF/timeline."""
    from promisecheck.proofs.trace import replay
    from promisecheck.scenarios.findings import finding
    f = finding(args.name)
    outputs = checked_outputs(args.trace, args.timeline)
    scn = f.scenario()
    found = f.trace(scn)
    if found is None:
        print(f"{f.name}: no longer reproduces on seed {f.seed}", file=sys.stderr)
        return EXIT_UNKNOWN
    rep = replay(scn, found.steps)
    if rep.mismatch or rep.states != found.states:
        print(f"{f.name}: the trace does not replay: {rep.mismatch}", file=sys.stderr)
        return EXIT_UNKNOWN
    sa = {"scenario": "xenonite", "finding": f.name, "configuration": f.configuration,
          "robots": f.robots, "containers": f.containers}
    shown = Shown(scn, found.states, found.steps, f.property, found.message)
    report_violation(shown, outputs, sa, tail=args.tail)
    return EXIT_VIOLATED


# ------------------------------------------------------------------------------------ main
class _Parser(argparse.ArgumentParser):
    """Bad command-line input exits with 3 (bad input), not argparse's 2 (our 'unknown'), and
    the error is one line."""

    def error(self, message: str) -> None:  # type: ignore[override]
        print(f"promisecheck: error: {CLI}: {one_line(message)} (see `{self.prog} --help`)",
              file=sys.stderr)
        raise SystemExit(EXIT_INPUT)


def _add_output_args(p: argparse.ArgumentParser, what: str) -> None:
    p.add_argument("--trace", default=None, help=f"write {what} as ITF JSON (into an existing folder)")
    p.add_argument("--timeline", default=None, help=f"draw {what} to FILE.png (into an existing folder)")


def _simulate_parser(sub) -> None:
    p = sub.add_parser("simulate", help="run a scenario with and without promises")
    _add_scenario_args(p)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--scheduler", choices=SCHEDULERS, default="effects-first",
                   help="effects-first (default): ending actions first, else seeded random; "
                        "random: seeded, uniform; cx: the CX's own deterministic choice "
                        "(salience, recency, goal priority; docs/cx.md §13; --seed unused)")
    p.add_argument("--planner", default=None, help="expand goals with a planner (kairos, aries, tamer)")
    p.add_argument("--planner-timeout", type=_seconds, default=None,
                   help="seconds per planner call (default 20; only with --planner)")
    p.add_argument("--max-steps", type=_integer(1), default=DEFAULT_MAX_STEPS,
                   help=f"stop each run after this many steps (default {DEFAULT_MAX_STEPS}; exit 2)")
    p.add_argument("--budget", type=_seconds, default=None,
                   help="stop each run after this many seconds of wall-clock time (exit 2)")
    p.add_argument("--timeline", default=None, help="draw the runs to FILE.png")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_simulate)


def _check_parser(sub) -> None:
    p = sub.add_parser("check", help="bounded model checking of the properties")
    _add_scenario_args(p)
    p.add_argument("--property", action="append", default=[])
    p.add_argument("--depth", type=_integer(0, MAX_DEPTH), default=None,
                   help="bmc/bfs: the depth (default 30); kind: the largest k; swarm: BMC steps "
                        f"from each start state (default {SWARM_K})")
    p.add_argument("--budget", type=_seconds, default=None, help="time budget in seconds")
    p.add_argument("--engine", choices=("bmc", "bfs", "kind", "pdr", "auto", "swarm"), default="auto",
                   help="auto (default): bmc and pdr side by side in two processes, per property "
                        "the first definitive answer (without --budget the prover gets 30 s, or "
                        "as long as bmc took, after bmc is done); bmc: bounded SMT; bfs: "
                        "explicit-state search, small scenarios only; kind: k-induction up to k = "
                        "--depth; pdr: IC3/PDR (z3 Spacer). kind and pdr prove for all depths, "
                        "with certificates re-checked by z3 and yices; "
                        "swarm: BMC for --depth steps from states along many simulated missions "
                        "(finds deep violations, proves nothing)")
    p.add_argument("--horizon", action="store_true",
                   help="kind/pdr: prove over the states up to the encoding's exact time range "
                        "(the timing lemmas of acyclicity need it); the verdict and certificate "
                        "say so")
    p.add_argument("--certificates", default=None, metavar="DIR",
                   help="write each proved property's certificate to DIR/PROPERTY.cert.json (kind/pdr: "
                        "an inductive invariant; bfs: the closed set of states)")
    p.add_argument("--json", action="store_true",
                   help="print one JSON object per property (verdict, depth, engine, seconds, "
                        "certificate and trace paths) instead of the table")
    p.add_argument("--solver", choices=SOLVERS, default=None,
                   help=f"bmc only: z3 solver set-up (default {SOLVERS[0]})")
    p.add_argument("--liveness", choices=("explicit", "bmc", "swarm"), default="explicit",
                   help="liveness properties: explicit search of the whole abstract state graph "
                        "(default), BMC for fair lassos of at most --depth steps, or fair "
                        "lassos on simulated missions (sampled: no lasso is unknown)")
    p.add_argument("--max-states", type=_integer(1), default=None,
                   help=f"bfs only: give up (unknown) beyond this many states "
                        f"(default {DEFAULT_MAX_STATES})")
    p.add_argument("--certify-max-states", type=_integer(1), default=None,
                   help="bfs only: certify a closed set of at most this many states (default "
                        f"{CERTIFY_MAX_STATES}; its cost per state is measured in docs/results.md)")
    p.add_argument("--workers", type=_integer(1), default=None,
                   help="bfs only: processes that certify a closed set, each a part of its "
                        "states (default 1)")
    p.add_argument("--reduction", choices=("none", "sleep"), default="none",
                   help="bfs only: sleep: partial-order reduction by sleep sets (proofs/por.py): "
                        "the same states and verdicts at the same depths from fewer transitions; "
                        "safety properties only")
    p.add_argument("--time", choices=TIME_BASES, default="absolute", dest="time_base",
                   help="bfs only: relative: tell states apart by their times relative to now "
                        "(proofs/timeshift.py), so that a search whose clock grows can still "
                        "close and prove (certified up to the encoding's horizon); violations "
                        "are rebuilt and replayed; anything else is unknown. Default depth "
                        f"{RELATIVE_DEPTH} levels")
    p.add_argument("--missions", type=_integer(1), default=None,
                   help="--engine swarm or --liveness swarm: stop after this many simulated "
                        "missions (default: until the budget runs out)")
    p.add_argument("--starts-per-mission", type=_integer(1), default=None,
                   help=f"swarm only: start states taken from each mission (default {SWARM_STARTS})")
    p.add_argument("--may-stall", action="append", default=[], metavar="ROBOT",
                   help="this robot (name or index) may fall silent while its goal is "
                        "dispatched (failure injection); repeatable")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--pending-timeout", type=_integer(0), default=None)
    g.add_argument("--no-timeouts", action="store_true")
    _add_output_args(p, "the counterexample")
    p.set_defaults(func=cmd_check)


def cmd_certify(args: argparse.Namespace) -> int:
    """Re-check a stored certificate against the scenario it names, with z3 and yices."""
    from promisecheck.proofs.certificate import Certificate, check_certificate, read_invariant
    from promisecheck.proofs.system import HorizonSystem, ScenarioSystem
    src = args.file
    try:
        size = Path(src).stat().st_size
        if size > 10_000_000:             # a closed set of Xenonite 2 x 2: 272 MB, a minute
            print(f"reading {src} ({size / 1e6:.0f} MB)", file=sys.stderr, flush=True)
        data = Path(src).read_bytes()
        if data[:2] == b"\x1f\x8b":       # gzip: that closed set is 52 MB by gzip -1
            data = gzip.decompress(data)
        doc = json.loads(data.decode("utf-8"))
    except (OSError, EOFError, zlib.error, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InputError(f"not a readable certificate: {exc}", source=src) from None
    if not (isinstance(doc, dict) and doc.get("format") == "promisecheck-certificate"):
        raise InputError("not a promisecheck certificate (expected format "
                         "'promisecheck-certificate')", source=src)
    if doc.get("kind", "invariant") not in ("invariant", "closed-set"):
        raise InputError(f"#kind: expected 'invariant' or 'closed-set', not {doc.get('kind')!r}",
                         source=src)
    if doc.get("kind") == "closed-set":
        return _certify_closed_set(args, doc, src)
    name, k, text = doc.get("property"), doc.get("k", 1), doc.get("invariant_smt2")
    from promisecheck.properties.claims import is_property, scope_error
    if not isinstance(name, str) or not is_property(name) or not isinstance(k, int) or k < 1 \
            or not isinstance(text, str):
        raise InputError("expected 'property' (a property name), 'k' (>= 1) and "
                         "'invariant_smt2' (text)", source=src)
    sa = doc.get("scenario_args")
    if not isinstance(sa, dict):
        raise InputError("#scenario_args must be an object", source=src)
    horizon = doc.get("horizon")
    if horizon is not None and (not isinstance(horizon, int) or isinstance(horizon, bool)):
        raise InputError("'horizon' must be an integer or null", source=src)
    scn = _replay_scenario(sa, src)
    system = ScenarioSystem(scn) if horizon is None else HorizonSystem(scn, horizon)
    if horizon is not None and not 0 <= horizon <= system.enc.w.max_now:
        raise InputError(f"'horizon' {horizon} is past the encoding's exact range "
                         f"(0..{system.enc.w.max_now})", source=src)
    if scope_error(name, scn):
        raise InputError(f"#property: {scope_error(name, scn)}", source=src)
    cert = Certificate(name, read_invariant(system, text, src), str(doc.get("engine")), k,
                       horizon=horizon)
    check_certificate(system, cert, args.timeout)
    for line in doc.get("readable") or []:
        print(f"  invariant: {str(line)[:150]}")
    return _certified(name, cert.checks, cert.confirmed)


def _certified(name: str, checks: dict[str, str], confirmed: bool) -> int:
    """What each solver said, and the exit code of `certify`."""
    for solver, answer in checks.items():
        print(f"{solver:<6} {'confirms' if answer == 'unsat' else 'does not confirm'}: {answer}")
    if confirmed:
        print(f"certificate of {name} re-checked: proved")
        return EXIT_OK
    print(f"certificate of {name} REJECTED", file=sys.stderr)
    return EXIT_REJECTED


def _certify_closed_set(args: argparse.Namespace, doc: dict, src: str) -> int:
    """Re-check an explicit search's closed set (proofs/closed_set.py)."""
    from promisecheck.proofs.closed_set import check_closed_set, closed_set_system, read_closed_set
    from promisecheck.properties.claims import is_property, scope_error
    name = doc.get("property")
    if not isinstance(name, str) or not is_property(name):
        raise InputError("expected 'property' (a property name)", source=src)
    sa = doc.get("scenario_args")
    if not isinstance(sa, dict):
        raise InputError("#scenario_args must be an object", source=src)
    cert = read_closed_set(doc, name, src)
    scn = _replay_scenario(sa, src)
    if scope_error(name, scn):
        raise InputError(f"#property: {scope_error(name, scn)}", source=src)
    system = closed_set_system(cert.system, scn, src)
    print(f"parsing {cert.size} members, then asking z3 and yices", file=sys.stderr, flush=True)

    def progress(done: int, total: int, seconds: float, solver: str) -> None:
        print(f"certifying ({solver}) {done}/{total} states  {seconds:7.1f} s", file=sys.stderr,
              flush=True)
    check_closed_set(system, cert, args.timeout, progress, src, args.workers)
    for line in cert.readable():
        print(f"  {line}")
    return _certified(name, cert.checks, cert.confirmed)


def _other_parsers(sub) -> None:
    p = sub.add_parser("certify", help="re-check a stored proof certificate with z3 and yices")
    p.add_argument("file")
    p.add_argument("--timeout", type=_seconds, default=600.0, help="seconds per solver query")
    p.add_argument("--workers", type=_integer(1), default=1,
                   help="processes that check a closed set, each a part of its members "
                        "(default 1; an invariant is checked in one)")
    p.set_defaults(func=cmd_certify)
    p = sub.add_parser("replay", help="replay an ITF trace on the executive")
    p.add_argument("file")
    p.set_defaults(func=cmd_replay)
    p = sub.add_parser("formula", help="From/Until of a formula: one JSON object from FILE or stdin")
    p.add_argument("file", nargs="?", help="the request (UTF-8 JSON); '-' or none: standard input")
    p.set_defaults(func=cmd_formula)
    p = sub.add_parser("pddl", help="write the planning problem of a goal with promises as TILs")
    _add_scenario_args(p)
    p.add_argument("--agent", required=True)
    p.add_argument("--goal", required=True)
    p.add_argument("--at", type=_integer(0), default=0,
                   help="seconds into the seeded run (0 up to the run's end)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default=".", help="folder for domain.pddl and problem.pddl "
                                             "(created if its parent exists)")
    p.add_argument("--force", action="store_true", help="overwrite existing files")
    p.set_defaults(func=cmd_pddl)
    from promisecheck.cli.scenario_files import add_commands
    add_commands(sub)
    p = sub.add_parser("catalogue", help="list the named scenarios and expected verdicts")
    p.set_defaults(func=cmd_catalogue)
    p = sub.add_parser("finding", help="reproduce a Xenonite finding and show its replayed trace")
    p.add_argument("name")
    p.add_argument("--tail", type=_integer(0), default=30, help="show only the last N steps (0: all)")
    _add_output_args(p, "the trace")
    p.set_defaults(func=cmd_finding)


def parser() -> argparse.ArgumentParser:
    top = _Parser(prog="promisecheck", description=__doc__.splitlines()[0])
    sub = top.add_subparsers(dest="command", required=True, parser_class=_Parser)
    _simulate_parser(sub)
    _check_parser(sub)
    _other_parsers(sub)
    register_sweep(sub)
    return top


def one_line(text: str) -> str:
    """text with every unprintable character (newlines, other line separators, control
    characters a user's input may carry) escaped, so that an error stays one line."""
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)


def _on_sigint(signum: int, frame) -> None:
    """Ctrl-C as KeyboardInterrupt, except inside a finalizer (`__del__`, e.g. z3's AstRef),
    where Python would print "Exception ignored" and drop it, so the run went on (seen once in
    tests/test_interrupt.py): there the signal is sent again 50 ms later, to land elsewhere."""
    f = frame
    while f is not None:
        if f.f_code.co_name == "__del__":
            import os
            import threading
            threading.Timer(0.05, os.kill, (os.getpid(), signum)).start()
            return
        f = f.f_back
    raise KeyboardInterrupt


def main(argv: Sequence[str] | None = None) -> int:
    """Run one command; its exit code (README.md, "Exit codes")."""
    import signal
    try:
        args = parser().parse_args(argv)
    except SystemExit as done:   # --help (0) or a bad command line (3, already printed)
        return done.code if isinstance(done.code, int) else EXIT_INPUT
    ours = signal.getsignal(signal.SIGINT) is signal.default_int_handler
    if ours:
        signal.signal(signal.SIGINT, _on_sigint)
    try:
        return _run_command(args)
    finally:
        if ours:
            signal.signal(signal.SIGINT, signal.default_int_handler)


def _run_command(args: argparse.Namespace) -> int:
    try:
        code = args.func(args)
        sys.stdout.flush()
        return code
    except InputError as exc:
        print(f"promisecheck: error: {one_line(str(exc))}", file=sys.stderr)
        return EXIT_INPUT
    except PromisecheckError as exc:
        print(f"promisecheck: {one_line(str(exc))}", file=sys.stderr)
        return EXIT_UNKNOWN
    except KeyboardInterrupt:
        print("promisecheck: interrupted", file=sys.stderr)
        return EXIT_UNKNOWN
    except ctypes.ArgumentError as exc:   # a Ctrl-C inside a z3 call (proofs/verdict.py)
        from promisecheck.proofs.verdict import interrupt_in_ctypes
        if not interrupt_in_ctypes(exc):
            raise
        print("promisecheck: interrupted", file=sys.stderr)
        return EXIT_UNKNOWN
    except BrokenPipeError:      # the reader went away (`| head`): the output was cut short
        quiet_stdout()
        return EXIT_UNKNOWN


if __name__ == "__main__":
    sys.exit(main())
