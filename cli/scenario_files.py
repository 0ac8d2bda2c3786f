"""`promisecheck new FILE` (a starter scenario file) and `promisecheck lint FILE`.

`new` writes FILE and its PDDL domain (FILE's stem + `-domain.pddl`) and refuses to overwrite
either.  `lint` loads and compiles the file (every error as FILE:LINE:COL, exit 3) and prints
warnings; exit 0 whether or not there are warnings.
"""
from __future__ import annotations

import argparse
from importlib import resources
from pathlib import Path

from promisecheck.model.errors import InputError

EXIT_OK = 0


def add_commands(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("new", help="write a starter scenario file (and its PDDL domain)")
    p.add_argument("file")
    p.set_defaults(func=cmd_new)
    p = sub.add_parser("lint", help="load and type-check a scenario file; warn about "
                       "unused predicates, unproducible promises, unformulable goal classes")
    p.add_argument("file")
    p.add_argument("--configuration", default=None)
    p.add_argument("--robots", type=int, default=None)
    p.add_argument("--containers", type=int, default=None)
    p.set_defaults(func=cmd_lint)


def starter_text(domain_name: str) -> tuple[str, str]:
    """The starter scenario (naming `domain_name`) and its domain, from the shipped files."""
    files = resources.files("promisecheck.scenarios") / "files"
    scenario = (files / "starter.cx").read_text(encoding="utf-8")
    domain = (files / "starter-domain.pddl").read_text(encoding="utf-8")
    return scenario.replace("starter-domain.pddl", domain_name).replace("THIS-FILE", "FILE"), domain


def cmd_new(args: argparse.Namespace) -> int:
    """Write FILE and FILE-domain.pddl; nothing is written if either exists."""
    target = Path(args.file)
    if target.suffix != ".cx":
        raise InputError("expected a file name ending in .cx", source=args.file)
    domain = target.with_name(target.stem + "-domain.pddl")
    for p in (target, domain):
        if p.exists():
            raise InputError("exists already; not overwritten (choose another name)",
                             source=str(p))
    if not target.parent.is_dir():
        raise InputError("its folder does not exist", source=args.file)
    scenario, dom = starter_text(domain.name)
    scenario = scenario.replace("FILE --depth", f"{target.name} --depth")
    try:
        with open(domain, "x", encoding="utf-8") as fh:
            fh.write(dom)
        with open(target, "x", encoding="utf-8") as fh:
            fh.write(scenario)
    except OSError as exc:
        raise InputError(f"cannot write: {exc.strerror}", source=str(exc.filename)) from None
    print(f"wrote {target} and {domain}; try: promisecheck check {target} --depth 5")
    return EXIT_OK


def cmd_lint(args: argparse.Namespace) -> int:
    from promisecheck.scenarios.lint import lint
    from promisecheck.scenarios.resolve import CLI_PARAMETERS, declared_parameters
    declared = declared_parameters(args.file)
    params = {k: getattr(args, k) for k in CLI_PARAMETERS
              if getattr(args, k, None) is not None and k in declared}
    warnings = lint(args.file, params)
    for w in warnings:
        print(w)
    print(f"{args.file}: loads and type-checks; {len(warnings)} warning(s)")
    return EXIT_OK
