"""The `promisecheck` command line: simulate, check, replay, formula, pddl.

Exit codes of `check`: 0 every property holds up to the depth, 1 a property is violated,
2 unknown (also when interrupted: the verdicts reached so far are printed), 3 bad input.
Exit codes of `replay`: 0 the trace replays from the scenario's initial state, every state
matches and its recorded violation (if any) is re-derived by the claims; 4 trace rejected
(it does not replay, a state differs, or the violation is not re-derived); 3 bad input (the
file is unreadable or malformed).  Errors are one line naming the file, the line and what was expected.
"""
from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path
from typing import Sequence

from promisecheck.model.errors import InputError, PromisecheckError
from promisecheck.model.scenario import Options, Scenario
from promisecheck.proofs.bmc import SOLVERS

EXIT_OK, EXIT_VIOLATED, EXIT_UNKNOWN, EXIT_INPUT = 0, 1, 2, 3


def _scenario(args: argparse.Namespace, promises: bool = True) -> Scenario:
    """xenonite (with --configuration/--robots/--containers) or a catalogue entry."""
    from dataclasses import replace
    from promisecheck.scenarios.catalogue import entry
    from promisecheck.scenarios.xenonite import xenonite, xenonite_spec
    from promisecheck.model.scenario import compile_scenario
    from promisecheck.scenarios.resolve import resolve_spec
    spec = resolve_spec(args, promises)   # a scenario file, or None for a built-in name
    if spec is not None:
        opts = spec.options
    elif args.scenario == "xenonite":
        spec = xenonite_spec(args.configuration, args.robots, args.containers, promises)
        opts = spec.options
    else:
        spec = entry(args.scenario).scenario().spec
        opts = spec.options
    timeout = getattr(args, "pending_timeout", None)
    if getattr(args, "no_timeouts", False):
        opts = replace(opts, pending_timeout=None)
    elif timeout is not None:
        if timeout < 0:
            raise InputError(f"--pending-timeout must be >= 0 seconds, got {timeout}", source="command line")
        opts = replace(opts, pending_timeout=timeout)
    if getattr(args, "semantics", None):
        opts = replace(opts, semantics=args.semantics)
    return compile_scenario(replace(spec, options=opts))


def _add_scenario_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", help="a scenario file (FILE.cx), xenonite, or a catalogue "
                   "scenario (promisecheck catalogue)")
    p.add_argument("--configuration", default="apr2022", choices=("apr2022", "dec2021"))
    p.add_argument("--robots", type=int, default=3)
    p.add_argument("--containers", type=int, default=5)
    p.add_argument("--semantics", choices=("cx", "paper"), default=None,
                   help="named semantics (default: cx, what the CX code does)")


# ------------------------------------------------------------------------------------ simulate
def cmd_simulate(args: argparse.Namespace) -> int:
    from promisecheck.model.simulate import simulate, summary
    from promisecheck.cli.timeline import draw_timeline
    from promisecheck.model.executive import apply_step
    results = {}
    runs = {}
    for label, promises in (("with_promises", True), ("without_promises", False)):
        from promisecheck.scenarios.resolve import is_scenario_file
        if args.scenario != "xenonite" and not is_scenario_file(args.scenario) and not promises:
            continue
        scn = _scenario(args, promises)
        record: list[dict] = []
        stepper, expander = _stepper(args, record)
        t0 = time.monotonic()
        try:
            run = simulate(scn, args.seed, stepper=stepper, scheduler=args.scheduler)
        finally:
            if expander is not None:
                expander.close()
        res = summary(run)
        res["seconds"] = round(time.monotonic() - t0, 2)
        if expander is not None:
            res["planning"] = planning_summary(record, args.planner)
        results[label], runs[label] = res, run
    if "without_promises" in results:
        a, b = results["with_promises"]["makespan"], results["without_promises"]["makespan"]
        results["ratio_with_over_without"] = round(a / b, 4) if a and b else None
    if args.timeline:
        base = Path(args.timeline)
        for label, run in runs.items():
            path = base if label == "with_promises" else base.with_name(base.stem + "-without-promises.png")
            draw_timeline(run, path)
            results[label]["timeline"] = str(path)
    if args.json:
        print(json.dumps(results, indent=1))
    else:
        for label in ("with_promises", "without_promises"):
            if label in results:
                r = results[label]
                print(f"{label.replace('_', ' '):<17} makespan {r['makespan']} s  ({r['status']}, "
                      f"{r['goals']} goals, {r['promise_based']} from promises, {r['steps']} steps)")
                if "planning" in r:
                    p = r["planning"]
                    sec = {k: "-" if p[k] is None else f"{p[k]:.3f} s" for k in ("median_s", "max_s", "max_planned_s")}
                    print(f"  planning ({p['planner']}): {p['calls']} planner calls, median {sec['median_s']}, "
                          f"max {sec['max_s']} per call (max {sec['max_planned_s']} of those "
                          f"that found a plan); outcomes {p['outcomes']}; "
                          f"{p['library_calls']} fixed plans from the library")
        if results.get("ratio_with_over_without"):
            print(f"ratio with/without: {results['ratio_with_over_without']}")
    return EXIT_OK


def _stepper(args: argparse.Namespace, record: list[dict]):
    """apply_step, with goals expanded by the planner when --planner is given."""
    from functools import partial
    from promisecheck.model.executive import apply_step
    if not args.planner:
        return apply_step, None
    from promisecheck.planning.expander import make_expander
    expander = make_expander(args.planner, timeout=args.planner_timeout, record=record)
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
    from promisecheck.proofs.trace import format_trace, to_itf, write_itf
    from promisecheck.properties.claims import PROPERTIES, wait_for_graph
    props = tuple(args.property) if args.property else PROPERTIES
    for p in props:
        if p not in PROPERTIES:
            raise InputError(f"unknown property '{p}'; expected one of {', '.join(PROPERTIES)}",
                             source="command line")
    if args.depth < 0:
        raise InputError(f"--depth must be >= 0, got {args.depth}", source="command line")
    scn = _scenario(args)

    verdicts = _run_engine(args, scn, props)
    print(f"\n{scn.name}  (engine {args.engine}, semantics {scn.options.semantics}, pending timeout "
          f"{scn.options.pending_timeout if scn.options.pending_timeout is not None else 'none'})")
    for p in props:
        print(f"  {p:<28} {verdicts[p].describe()}")
    code = EXIT_OK
    if any(v.status == UNKNOWN for v in verdicts.values()):
        code = EXIT_UNKNOWN
    violated = [v for v in verdicts.values() if v.status == VIOLATED]
    if violated:
        code = EXIT_VIOLATED
        v = violated[0]
        cx = v.trace
        print("\ncounterexample (replayed on the executive):")
        print(format_trace(scn, cx.states, cx.steps, f"{v.property}: {v.reason}"))
        g = wait_for_graph(scn, cx.states[-1])
        if g.number_of_edges():
            print("wait-for edges in the last state: " + "; ".join(
                f"{g.nodes[a]['label']} → {g.nodes[b]['label']} ({d['why']})" for a, b, d in g.edges(data=True)))
        if args.trace:
            doc = to_itf(scn, cx.states, cx.steps, f"{v.property}: {v.reason}", _scenario_args(args))
            print(f"trace written to {write_itf(args.trace, doc)}")
        if args.timeline:
            from promisecheck.model.simulate import Run
            from promisecheck.cli.timeline import draw_timeline
            run = Run(scn, cx.states, cx.steps, status=f"violates {v.property}")
            print(f"timeline written to {draw_timeline(run, args.timeline)}")
    return code


def _run_engine(args: argparse.Namespace, scn: Scenario, props: tuple[str, ...]) -> dict:
    """bmc (symbolic, bounded) or bfs (explicit states, for small scenarios), with a progress
    line per depth on stderr."""
    if args.engine == "bfs":
        from promisecheck.proofs.explicit import check_explicit

        def states(pr) -> None:
            print(f"depth {pr.depth:>3}  {pr.seconds:7.1f} s  {pr.states} states", file=sys.stderr, flush=True)
        found = check_explicit(scn, props, args.depth, budget=args.budget, progress=states,
                               max_states=args.max_states)
        return {v.property: v for v in found}
    from promisecheck.proofs.bmc import bmc

    def progress(pr) -> None:
        if pr.building:
            print(f"building    {pr.seconds:7.1f} s  {pr.building}", file=sys.stderr, flush=True)
            return
        print(f"depth {pr.depth:>3}  {pr.seconds:7.1f} s  open: {', '.join(pr.open) or '-'}",
              file=sys.stderr, flush=True)
    return bmc(scn, props, args.depth, args.budget, progress, solver=args.solver)


def _scenario_args(args: argparse.Namespace) -> dict:
    from promisecheck.scenarios.resolve import file_meta
    return {**{k: getattr(args, k, None) for k in ("scenario", "configuration", "robots", "containers",
                                                    "semantics", "pending_timeout", "no_timeouts")},
            **file_meta(args)}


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
    derived, why = (None, rep.mismatch) if rep.mismatch else rederive_violation(
        scn, doc["#meta"].get("violation"), rep.states, rep.steps)
    print(format_trace(scn, rep.states, rep.steps, derived))
    if why:
        print(f"promisecheck: trace rejected: {src}: {why}", file=sys.stderr)
        return EXIT_REJECTED
    print("replayed: every state matches the trace"
          + ("; the violation is re-derived on the replayed states" if derived else ""))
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
    "semantics": (str,), "pending_timeout": (int,), "no_timeouts": (bool,)}


def _replay_namespace(sa: dict) -> argparse.Namespace:
    """The scenario arguments an ITF trace recorded, checked as `check`'s parser would check
    them, as `check` would have parsed them (xenonite's sizes only for xenonite)."""
    for key, types in _REPLAY_ARGS.items():
        v = sa.get(key)
        if v is not None and (not isinstance(v, types) or (bool not in types and isinstance(v, bool))):
            raise InputError(f"{key} must be a {types[0].__name__}, got {v!r}")
    for key, choices in (("configuration", ("apr2022", "dec2021")), ("semantics", ("cx", "paper"))):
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
                              no_timeouts=bool(sa.get("no_timeouts")))


# ------------------------------------------------------------------------------------ formula, pddl
def cmd_formula(args: argparse.Namespace) -> int:
    from promisecheck.cli.formula import answer_text
    if args.file:
        try:
            text, src = Path(args.file).read_text(), args.file
        except OSError as exc:
            raise InputError(f"cannot read: {exc.strerror}", source=args.file) from None
    else:
        text, src = sys.stdin.read(), "<stdin>"
    print(answer_text(text, source=src))
    return EXIT_OK


def cmd_pddl(args: argparse.Namespace) -> int:
    from promisecheck.planning.expander import write_pddl
    from promisecheck.model.simulate import simulate
    scn = _scenario(args)
    if args.agent not in scn.agents:
        raise InputError(f"unknown agent '{args.agent}'; expected one of {', '.join(scn.agents)}",
                         source="command line")
    a = scn.agents.index(args.agent)
    names = {scn.slots[i].name: i for i in scn.agent_slots[a]}
    if args.goal not in names:
        raise InputError(f"unknown goal '{args.goal}' for {args.agent}; e.g. {', '.join(list(names)[:4])}",
                         source="command line")
    run = simulate(scn, args.seed, time_bound=args.at)
    state = next((s for s in run.states if s.now >= args.at), run.final)
    dom, prob = write_pddl(scn, state, a, names[args.goal], args.out, overwrite=args.force)
    print(f"domain:  {dom}\nproblem: {prob}  (state of a seeded run at t={state.now})")
    return EXIT_OK


def cmd_catalogue(args: argparse.Namespace) -> int:
    from promisecheck.scenarios.catalogue import CATALOGUE
    for e in CATALOGUE:
        bad = [p for p, v in e.expected.items() if v == "violated"]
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
    from promisecheck.scenarios.findings import finding
    from promisecheck.proofs.trace import format_trace, replay, to_itf, write_itf
    f = finding(args.name)
    scn = f.scenario()
    found = f.trace(scn)
    if found is None:
        print(f"{f.name}: no longer reproduces on seed {f.seed}", file=sys.stderr)
        return EXIT_UNKNOWN
    rep = replay(scn, found.steps)
    if rep.mismatch or rep.states != found.states:
        print(f"{f.name}: the trace does not replay: {rep.mismatch}", file=sys.stderr)
        return EXIT_UNKNOWN
    print(format_trace(scn, found.states, found.steps, f"{f.property}: {found.message}",
                       tail=args.tail))
    if args.trace:
        sa = {"scenario": "xenonite", "finding": f.name, "configuration": f.configuration,
              "robots": f.robots, "containers": f.containers}
        doc = to_itf(scn, found.states, found.steps, f"{f.property}: {found.message}", sa)
        print(f"trace written to {write_itf(args.trace, doc)}")
    if args.timeline:
        from promisecheck.model.simulate import Run
        from promisecheck.cli.timeline import draw_timeline
        run = Run(scn, found.states, found.steps, status=f"violates {f.property}")
        print(f"timeline written to {draw_timeline(run, args.timeline)}")
    return EXIT_VIOLATED


# ------------------------------------------------------------------------------------ main
class _Parser(argparse.ArgumentParser):
    """Bad command-line input exits with 3 (bad input), not argparse's 2 (our 'unknown')."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.print_usage(sys.stderr)
        print(f"promisecheck: error: {message} (command line)", file=sys.stderr)
        raise SystemExit(EXIT_INPUT)


def parser() -> argparse.ArgumentParser:
    top = _Parser(prog="promisecheck", description=__doc__.splitlines()[0])
    sub = top.add_subparsers(dest="command", required=True)
    p = sub.add_parser("simulate", help="run a scenario with and without promises")
    _add_scenario_args(p)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--scheduler", choices=("effects-first", "random"), default="effects-first")
    p.add_argument("--planner", default=None, help="expand goals with a planner (kairos, aries, tamer)")
    p.add_argument("--planner-timeout", type=float, default=20.0)
    p.add_argument("--timeline", default=None, help="draw the runs to FILE.png")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_simulate)
    p = sub.add_parser("check", help="bounded model checking of the properties")
    _add_scenario_args(p)
    p.add_argument("--property", action="append", default=[])
    p.add_argument("--depth", type=int, default=30)
    p.add_argument("--budget", type=float, default=None, help="time budget in seconds")
    p.add_argument("--engine", choices=("bmc", "bfs"), default="bmc",
                   help="bmc: bounded SMT (default); bfs: explicit-state search, small scenarios only")
    p.add_argument("--solver", choices=SOLVERS, default=SOLVERS[0], help="z3 solver set-up for bmc")
    p.add_argument("--max-states", type=int, default=200_000, help="bfs: give up (unknown) beyond this")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--pending-timeout", type=int, default=None)
    g.add_argument("--no-timeouts", action="store_true")
    p.add_argument("--trace", default=None, help="write the counterexample as ITF JSON")
    p.add_argument("--timeline", default=None, help="draw the counterexample to FILE.png")
    p.set_defaults(func=cmd_check)
    p = sub.add_parser("replay", help="replay an ITF trace on the executive")
    p.add_argument("file")
    p.set_defaults(func=cmd_replay)
    p = sub.add_parser("formula", help="From/Until of a formula: one JSON object on stdin")
    p.add_argument("file", nargs="?")
    p.set_defaults(func=cmd_formula)
    p = sub.add_parser("pddl", help="write the planning problem of a goal with promises as TILs")
    _add_scenario_args(p)
    p.add_argument("--agent", required=True)
    p.add_argument("--goal", required=True)
    p.add_argument("--at", type=int, default=0)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default=".")
    p.add_argument("--force", action="store_true", help="overwrite existing files")
    p.set_defaults(func=cmd_pddl)
    from promisecheck.cli.scenario_files import add_commands
    add_commands(sub)
    p = sub.add_parser("catalogue", help="list the named scenarios and expected verdicts")
    p.set_defaults(func=cmd_catalogue)
    p = sub.add_parser("finding", help="reproduce a Xenonite finding and show its replayed trace")
    p.add_argument("name")
    p.add_argument("--tail", type=int, default=30, help="show only the last N steps (0: all)")
    p.add_argument("--trace", default=None, help="write the trace as ITF JSON")
    p.add_argument("--timeline", default=None, help="draw the trace to FILE.png")
    p.set_defaults(func=cmd_finding)
    return top


def main(argv: Sequence[str] | None = None) -> int:
    args = parser().parse_args(argv)
    try:
        return args.func(args)
    except InputError as exc:
        print(f"promisecheck: error: {exc}", file=sys.stderr)
        return EXIT_INPUT
    except PromisecheckError as exc:
        print(f"promisecheck: {exc}", file=sys.stderr)
        return EXIT_UNKNOWN
    except KeyboardInterrupt:
        print("promisecheck: interrupted", file=sys.stderr)
        return EXIT_UNKNOWN


if __name__ == "__main__":
    sys.exit(main())
