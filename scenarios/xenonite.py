"""The Xenonite evaluation scenario (docs/xenonite.md), loaded from its shipped file.

The source of truth is `files/xenonite.cx` (with `files/xenonite-<configuration>.pddl`): two
configurations, ``apr2022`` (the branch head the paper's numbers most likely come from, the
default) and ``dec2021``; robots and containers are parameters (3 and 5 by default).
"""
from __future__ import annotations

from dataclasses import replace
from importlib import resources

from promisecheck.model.errors import InputError
from promisecheck.model.scenario import Options, Scenario, ScenarioSpec, compile_scenario

CONFIGURATIONS: tuple[str, ...] = ("apr2022", "dec2021")


def xenonite_file() -> str:
    """The path of the shipped Xenonite scenario file."""
    return str(resources.files("promisecheck.scenarios") / "files" / "xenonite.cx")


def xenonite_spec(configuration: str = "apr2022", robots: int = 3, containers: int = 5,
                  promises: bool = True, options: Options | None = None) -> ScenarioSpec:
    """The Xenonite scenario.  `promises=False` sets every lookahead to 0, which disables
    formulation from promises (the paper's baseline)."""
    from promisecheck.scenarios.loader import load
    if configuration not in CONFIGURATIONS:
        raise InputError(f"unknown configuration '{configuration}', expected one of "
                         f"{', '.join(CONFIGURATIONS)}", source="xenonite")
    if not 1 <= robots <= 9 or not 1 <= containers <= 20:
        raise InputError(f"robots must be 1..9 and containers 1..20, got {robots} and "
                         f"{containers}", source="xenonite")
    spec = load(xenonite_file(), {"configuration": configuration, "robots": robots,
                                  "containers": containers}, promises=promises).spec
    return spec if options is None else replace(spec, options=options)


def xenonite(configuration: str = "apr2022", robots: int = 3, containers: int = 5,
             promises: bool = True, options: Options | None = None) -> Scenario:
    return compile_scenario(xenonite_spec(configuration, robots, containers, promises, options))
