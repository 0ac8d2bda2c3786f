"""What the command line's scenario argument names: a scenario file, or a built-in name.

`resolve_spec` is the one function cli/main.py calls: a path (ending in `.cx`, or an existing
file) is loaded with the loader, the command line's --configuration/--robots/--containers
passed as parameters when the file declares them; a built-in name gives None (the caller's
own lookup, which itself loads the shipped files).  `file_meta` is what a trace records so
that replay can tell whether the file changed since.
"""
from __future__ import annotations

import argparse
import os
from typing import Mapping

from promisecheck.model.scenario import ScenarioSpec
from promisecheck.scenarios.loader import file_hash, load

CLI_PARAMETERS = ("configuration", "robots", "containers")


def is_scenario_file(name: str | None) -> bool:
    return bool(name) and (name.endswith(".cx") or os.path.isfile(name))


def declared_parameters(path: str) -> frozenset[str]:
    """The names of the file's (parameter ...) clauses (and those of the file it extends)."""
    from promisecheck.scenarios.loader import parameter_names
    return parameter_names(path)


def resolve_spec(args: argparse.Namespace, promises: bool = True) -> ScenarioSpec | None:
    """The spec of a scenario file named by `args.scenario`, or None for a built-in name."""
    name = getattr(args, "scenario", None)
    if not is_scenario_file(name):
        return None
    return load(name, cli_parameters(args), promises=promises).spec


def cli_parameters(args: argparse.Namespace) -> dict[str, object]:
    """The command line's parameter values that the named file declares."""
    declared = declared_parameters(args.scenario)
    return {k: getattr(args, k) for k in CLI_PARAMETERS
            if k in declared and getattr(args, k, None) is not None}


def file_meta(args: argparse.Namespace) -> dict:
    """`scenario_file` (absolute path), `scenario_parameters` and `scenario_sha256` (of the
    file and every file it reads) when the scenario is a file, else {}."""
    name = getattr(args, "scenario", None)
    if not is_scenario_file(name):
        return {}
    from promisecheck.scenarios.loader import files_read
    params = cli_parameters(args)
    return {"scenario_file": os.path.abspath(name), "scenario_parameters": params,
            "scenario_sha256": file_hash(files_read(name, params))}


def changed_note(meta: Mapping[str, object]) -> str | None:
    """A one-line note when the scenario file a trace names changed (or vanished) since."""
    path, want = meta.get("scenario_file"), meta.get("scenario_sha256")
    if not isinstance(path, str) or not isinstance(want, str):
        return None
    if not os.path.isfile(path):
        return f"note: the trace's scenario file {path} no longer exists"
    from promisecheck.model.errors import InputError
    from promisecheck.scenarios.loader import files_read
    params = meta.get("scenario_parameters")
    try:
        got = file_hash(files_read(path, params if isinstance(params, dict) else None))
    except InputError as exc:
        return f"note: the trace's scenario file no longer loads: {exc}"
    if got != want:
        return (f"note: the scenario file {path} (or a file it reads) changed since the trace "
                f"was written: sha256 {want[:12]}… then, {got[:12]}… now")
    return None
