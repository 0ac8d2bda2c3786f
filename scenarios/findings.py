"""What the checker finds on Xenonite itself, as named catalogue entries with replayed traces.

BMC does not reach a whole Xenonite mission (about 1100 steps; see docs/results.md), so each
finding is a property violation on a simulated run of a shipped configuration: the run is
replayed on the executive, the property's concrete check names the violating step, and the
encoding's symbolic form of the same claim is asked to agree on exactly that step.  A finding
whose trace stops reproducing (because the executive or the scenario changed) fails its test
rather than silently disappearing.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from promisecheck.model.errors import InputError
from promisecheck.model.scenario import Scenario, compile_scenario
from promisecheck.model.simulate import simulate
from promisecheck.model.state import State, Step
from promisecheck.properties.claims import claim_kinds, violation_at
from promisecheck.scenarios.xenonite import xenonite_spec


@dataclass(frozen=True)
class Finding:
    """A violation of `property` on Xenonite (`configuration`, robots, containers), found on
    the run with `seed` and `scheduler`: the first step whose message contains every string
    in `match`."""
    name: str
    description: str
    property: str
    match: tuple[str, ...]
    configuration: str = "apr2022"
    robots: int = 2
    containers: int = 2
    seed: int = 0
    scheduler: str = "effects-first"
    may_stall: tuple[int, ...] = ()        # robots (by index) that may fall silent while dispatched
    pending_timeout: int | None = None

    def scenario(self) -> Scenario:
        spec = xenonite_spec(self.configuration, self.robots, self.containers)
        agents = tuple(dataclasses.replace(a, may_stall=i in self.may_stall)
                       for i, a in enumerate(spec.agents))
        options = dataclasses.replace(spec.options, pending_timeout=self.pending_timeout)
        return compile_scenario(dataclasses.replace(spec, agents=agents, options=options))

    def trace(self, scn: Scenario | None = None) -> "FoundTrace | None":
        """The run's prefix up to and including the violating step, or None if it is gone."""
        scn = scn or self.scenario()
        run = simulate(scn, self.seed, scheduler=self.scheduler, time_bound=1500)
        for i in range(len(run.steps)):
            for kind in claim_kinds(self.property):
                at = i + 1 if kind == "state" else i
                msg = violation_at(scn, self.property, kind, run.states, run.steps, at)
                if msg and all(m in msg for m in self.match):
                    return FoundTrace(self, run.states[:i + 2], run.steps[:i + 1], kind, msg)
        return None


@dataclass(frozen=True)
class FoundTrace:
    finding: Finding
    states: list[State]
    steps: list[Step]
    kind: str          # the claim is on the last state ("state") or the last step ("step")
    message: str


FINDINGS: tuple[Finding, ...] = (
    Finding("xenonite-fill-container-mine-promise",
            "FILL-CONTAINER promises the mine occupied (not location-is-free ?mine, +22), but "
            "move-from-plaza has no occupancy effect: the goal completes with the mine still free",
            "promises_kept", ("FILL-CONTAINER", "not (location-is-free", "withdrawing")),
    Finding("xenonite-deliver-filled-late",
            "DELIVER promises the machine FILLED 12 s after formulation, but the moves alone take "
            "longer: at its valid-at the machine is not FILLED",
            "promises_kept", ("DELIVER-MACHINE", "(machine-in-state", "FILLED", "valid-at")),
    Finding("xenonite-deliver-start-base",
            "DELIVER promises its start location free (+10); from BASE, which is never "
            "location-is-free, the promise cannot be kept",
            "promises_kept", ("DELIVER-MACHINE", "(location-is-free BASE)", "withdrawing")),
    Finding("xenonite-start-machine-not-filled",
            "START-MACHINE promises the machine no longer FILLED 5 s after formulation; the "
            "machine leaves FILLED only when start-machine ends",
            "promises_kept", ("START-MACHINE", "not (machine-in-state", "FILLED", "valid-at")),
    Finding("xenonite-stalled-robot-deadlock",
            "a robot that falls silent while its goal is dispatched keeps its locks and its "
            "place; the other robot runs out of goals it may formulate and the team stops. "
            "Pending timeouts do not help: they fail waiting goals, not a silent robot's",
            "deadlock_freedom", ("deadlock at",), scheduler="random", seed=2, may_stall=(0,),
            pending_timeout=30),
)


def finding(name: str) -> Finding:
    for f in FINDINGS:
        if f.name == name:
            return f
    raise InputError(f"unknown finding '{name}'; expected one of: " + ", ".join(f.name for f in FINDINGS),
                     source="command line")
