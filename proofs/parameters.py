"""Scenario parameters a sweep varies, by name, and what each one changes in a ScenarioSpec.

Names (docs/sweeps.md): ``pending_timeout`` (Options.pending_timeout); ``latency``
(Options.latency: how late lock answers, plans and promise replication may be); ``lookahead[C]`` (the
lookahead of goal class C, or of every class of family C); ``offset[C:i]`` (the offset of
promise i of class or family C); ``duration[a]`` (both duration bounds of action a) and
``duration_max[a]`` (its upper bound); ``robots`` and ``containers`` (xenonite only: they
rebuild the scenario).  A name that does not exist is an InputError listing what exists.
"""
from __future__ import annotations

import re
from dataclasses import replace
from typing import Mapping

from promisecheck.model.errors import InputError
from promisecheck.model.scenario import ActionSpec, GoalClassSpec, ScenarioSpec

CLI = "command line"
SIZES = ("robots", "containers")
_INDEXED = re.compile(r"^(lookahead|offset|duration|duration_max)\[([^\]]+)\]$")


def base_spec(scenario: str, xenonite_args: Mapping[str, object],
              params: Mapping[str, int]) -> ScenarioSpec:
    """The scenario's spec before the non-size parameters: xenonite is rebuilt with the
    robots/containers of `params` when given; a catalogue entry has no sizes."""
    from promisecheck.scenarios.catalogue import entry
    from promisecheck.scenarios.xenonite import xenonite_spec
    if scenario == "xenonite":
        a = dict(xenonite_args)
        for k in SIZES:
            if k in params:
                a[k] = params[k]
        return xenonite_spec(str(a.get("configuration", "apr2022")), int(a.get("robots", 3)),
                             int(a.get("containers", 5)))
    return entry(scenario).scenario().spec


def parameter_names(spec: ScenarioSpec, xenonite: bool) -> list[str]:
    """Every parameter name that exists for this scenario (families written once)."""
    names = ["pending_timeout", "latency"] + (list(SIZES) if xenonite else [])
    classes = _class_keys(spec)
    names += [f"lookahead[{c}]" for c in classes]
    for c in classes:
        n = len(_matching_classes(spec, c)[0].promises)
        names += [f"offset[{c}:{i}]" for i in range(n)]
    for a in spec.actions:
        names += [f"duration[{a.name}]", f"duration_max[{a.name}]"]
    return names


def _class_keys(spec: ScenarioSpec) -> list[str]:
    fams = [g.family for g in spec.goal_classes]
    keys = list(dict.fromkeys(fams))
    keys += [g.name for g in spec.goal_classes if g.name not in keys]
    return keys


def _matching_classes(spec: ScenarioSpec, key: str) -> list[GoalClassSpec]:
    return [g for g in spec.goal_classes if key in (g.name, g.family)]


def check_names(spec: ScenarioSpec, xenonite: bool, names: list[str]) -> None:
    """InputError (one line) for the first name that is not a parameter of the scenario."""
    known = parameter_names(spec, xenonite)
    for n in names:
        if n not in known:
            raise InputError(f"--param: '{n}' is not a parameter of '{spec.name}'; expected one "
                             f"of: {', '.join(known)}", source=CLI)


def apply_params(spec: ScenarioSpec, params: Mapping[str, int]) -> ScenarioSpec:
    """spec with every non-size parameter of `params` set (names already checked)."""
    for name, value in params.items():
        if name in SIZES:
            continue
        if name in ("pending_timeout", "latency"):
            spec = replace(spec, options=replace(spec.options, **{name: value}))
            continue
        m = _INDEXED.match(name)
        assert m is not None, name
        kind, key = m.groups()
        spec = _apply_indexed(spec, kind, key, value)
    return spec


def _apply_indexed(spec: ScenarioSpec, kind: str, key: str, value: int) -> ScenarioSpec:
    if kind.startswith("duration"):
        return replace(spec, actions=tuple(_duration(a, kind, key, value) for a in spec.actions))
    if kind == "lookahead":
        return _replace_classes(spec, key, lambda g: replace(g, lookahead=value))
    cls, index = key.rsplit(":", 1)

    def offset(g: GoalClassSpec) -> GoalClassSpec:
        ps = list(g.promises)
        ps[int(index)] = replace(ps[int(index)], offset=value)
        return replace(g, promises=tuple(ps))
    return _replace_classes(spec, cls, offset)


def _replace_classes(spec: ScenarioSpec, key: str, change) -> ScenarioSpec:
    return replace(spec, goal_classes=tuple(change(g) if key in (g.name, g.family) else g
                                            for g in spec.goal_classes))


def _duration(a: ActionSpec, kind: str, key: str, value: int) -> ActionSpec:
    if a.name != key:
        return a
    if kind == "duration":
        return replace(a, duration=(value, value))
    if value < a.duration[0]:
        raise InputError(f"duration_max[{key}]={value} is below its lower bound "
                         f"{a.duration[0]}", source=CLI)
    return replace(a, duration=(a.duration[0], value))


__all__ = ["base_spec", "parameter_names", "check_names", "apply_params", "SIZES"]
