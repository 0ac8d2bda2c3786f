"""A catalogue of named tiny scenarios with the expected verdict of every property.

The paper's running example (one machine, StartMachine and CleanMachine; Scenarios 1–4) and
one planted bug per property.  The source of truth is the shipped files:
`files/running-example.cx` and one `files/catalogue/NAME.cx` per entry, which extends it (or,
for xenonite-start-machine-waits, the cut-down Xenonite `files/xenonite-one-machine.cx`),
sets its parameters and states the expected verdicts (`expected[p]` is "holds", no
counterexample up to `depth`, or "violated"; `liveness[p]` the same for the liveness
properties an entry states, over its whole abstract graph).  Every engine runs the whole catalogue
(tests/test_catalogue.py).  `Mini` and `mini_spec` build ad-hoc variants of the same file.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field, replace
from importlib import resources

from promisecheck.model.errors import InputError
from promisecheck.model.scenario import Options, Scenario, ScenarioSpec, compile_scenario

ALL = ("deadlock_freedom", "promise_graph_acyclic", "timeout_soundness",
       "resources_held_exclusively", "lifecycle_legal", "promises_kept", "promises_achieved")
NAMES = ("scenario1", "scenario2", "scenario3", "scenario4", "bug-promises-at-formulation",
         "bug-no-timeout-promiser-fails", "bug-timeout-shorter-than-promise",
         "bug-take-delayed-resource", "bug-lock-kept-on-failure", "bug-promise-kept-on-failure",
         "bug-reject-to-formulated", "promise-late", "mutual-rejection", "promise-of-the-present",
         "promise-consumed-early", "xenonite-start-machine-waits", "promiser-fails-with-timeout")
DEFAULT_END = "(exists (?c - container) (container-filled ?c PROCESSITE))"


def files_dir() -> str:
    return str(resources.files("promisecheck.scenarios") / "files")


@dataclass(frozen=True)
class Mini:
    """Parameters of the running example (files/running-example.cx)."""
    robots: tuple[str, ...] = ("WALL-E", "R2D2")
    starters: tuple[str, ...] = ("WALL-E",)
    cleaners: tuple[str, ...] = ("R2D2",)
    clean_lookahead: int = 25
    ready_offset: int = 10
    idle_offset: int = 40
    clean_needs_machine: bool = False   # the paper's Scenario 4: CleanMachine requires M1
    start_may_fail: bool = False
    may_stall: tuple[str, ...] = ()
    move_duration: int = 5
    filled_offset: int | None = None   # StartMachine also promises M1 FILLED at this offset
    start_then_move: bool = False      # StartMachine's plan moves its robot after starting M1
    end: str = DEFAULT_END             # the default, or one flat literal such as (robot-at R L)
    options: Options = field(default_factory=Options)


def mini_parameters(k: Mini) -> dict[str, object]:
    """The file parameters for these knobs (options are applied to the spec afterwards)."""
    out: dict[str, object] = {f.name.replace("_", "-"): getattr(k, f.name)
                              for f in dataclasses.fields(k) if f.name != "options"}
    out["robot-names"] = out.pop("robots")   # not "robots": the command line's --robots is a count
    for key in ("clean-needs-machine", "start-may-fail", "start-then-move"):
        out[key] = "yes" if out[key] else "no"
    out["filled-offset"] = "none" if k.filled_offset is None else k.filled_offset
    out["end"] = _end_parameter(k.end)
    return out


def _end_parameter(end: str) -> object:
    """The file's `end` parameter: `default`, or the atoms of one flat literal."""
    if end == DEFAULT_END:
        return "default"
    atoms = end.strip().removeprefix("(").removesuffix(")").split()
    if not (end.strip().startswith("(") and end.strip().endswith(")")) or not atoms \
            or any(c in "()" for a in atoms for c in a):
        raise InputError(f"Mini.end: expected the default end or one flat literal such as "
                         f"(robot-at WALL-E M1-OUTPUT), got {end!r}", source="catalogue.Mini")
    return tuple(atoms)


def mini_spec(name: str, k: Mini) -> ScenarioSpec:
    """One machine M1 (FILLED), robots at BASE each carrying an empty container."""
    from promisecheck.scenarios.loader import load
    spec = load(f"{files_dir()}/running-example.cx", mini_parameters(k)).spec
    return replace(spec, name=name, options=k.options)


@dataclass(frozen=True)
class Entry:
    name: str
    description: str
    path: str
    expected: dict[str, str]
    depth: int = 40
    planted: str | None = None   # which property the planted bug is for
    slow: bool = False           # more than a minute of BMC: run with -m slow
    liveness: dict[str, str] = field(default_factory=dict)
    """The liveness verdicts the entry states (properties/liveness.py), over the whole
    abstract graph: "violated" (a replayed fair lasso) or "holds" (every state explored)."""

    def scenario(self) -> Scenario:
        from promisecheck.scenarios.loader import load
        return compile_scenario(load(self.path).spec)


def load_entry(name: str) -> Entry:
    """A catalogue entry from its shipped file."""
    from promisecheck.scenarios.loader import load
    path = f"{files_dir()}/catalogue/{name}.cx"
    info = load(path).catalogue
    if info is None:
        raise InputError("expected a (catalogue ...) clause", source=path)
    return Entry(name, info.description, path, dict(info.expected), info.depth, info.planted,
                 info.slow, dict(info.liveness))


CATALOGUE: tuple[Entry, ...] = tuple(load_entry(n) for n in NAMES)


def entry(name: str) -> Entry:
    for e in CATALOGUE:
        if e.name == name:
            return e
    raise InputError(f"unknown scenario '{name}'; expected xenonite or one of: "
                     + ", ".join(e.name for e in CATALOGUE), source="command line")
