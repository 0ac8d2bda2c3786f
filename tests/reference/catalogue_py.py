"""The catalogue as a Python definition before scenario files (commit 4268c8a), frozen for
tests/test_scenario_files.py.  Updated as branch wip-locks (issue 12) changed that Python:
the knobs filled_offset, start_then_move and end, the seventh property, the changed verdicts
and the three new entries."""
from __future__ import annotations

from dataclasses import dataclass

from promisecheck.model.errors import InputError
from promisecheck.model.scenario import (
    ActionSpec,
    AgentSpec,
    EffectSpec,
    GoalClassSpec,
    Options,
    PlanSpec,
    PredicateSpec,
    PromiseSpec,
    Scenario,
    ScenarioSpec,
    compile_scenario,
)
from promisecheck.model.scenario import ConditionSpec as C

ALL = ("deadlock_freedom", "promise_graph_acyclic", "timeout_soundness",
       "resources_held_exclusively", "lifecycle_legal", "promises_kept", "promises_achieved")


def _e(pred: str, *terms: str, pos: bool = True) -> EffectSpec:
    return EffectSpec(pred, terms, pos)


# The knobs are the input both definitions take, not what this file freezes.
from promisecheck.scenarios.catalogue import Mini  # noqa: E402


def mini_spec(name: str, k: Mini) -> ScenarioSpec:
    """One machine M1 (FILLED), robots at BASE each carrying an empty container."""
    conts = {r: f"C{i + 1}" for i, r in enumerate(k.robots)}
    preds = (PredicateSpec("robot-at", ("robot", "location")),
             PredicateSpec("robot-carries", ("robot", "container"), replicated=False),
             PredicateSpec("container-can-be-filled", ("container",)),
             PredicateSpec("container-filled", ("container", "material")),
             PredicateSpec("machine-in-state", ("machine", "machine-state")),
             PredicateSpec("can-start", ("robot",)), PredicateSpec("can-clean", ("robot",)))
    actions = (
        ActionSpec("move", (("?r", "robot"), ("?from", "location"), ("?to", "location")),
                   (C("start", "(robot-at ?r ?from)"),),
                   (_e("robot-at", "?r", "?from", pos=False), _e("robot-at", "?r", "?to")),
                   (k.move_duration, k.move_duration), float(k.move_duration)),
        ActionSpec("start-machine", (("?m", "machine"),), (C("start", "(machine-in-state ?m FILLED)"),),
                   (_e("machine-in-state", "?m", "FILLED", pos=False), _e("machine-in-state", "?m", "READY")),
                   (4, 4), 4.0, may_fail=k.start_may_fail),
        ActionSpec("collect-processite", (("?r", "robot"), ("?m", "machine"), ("?c", "container")),
                   (C("all", "(robot-at ?r M1-OUTPUT)"), C("start", "(machine-in-state ?m READY)"),
                    C("start", "(robot-carries ?r ?c)"), C("start", "(container-can-be-filled ?c)")),
                   (_e("container-can-be-filled", "?c", pos=False), _e("machine-in-state", "?m", "READY", pos=False),
                    _e("container-filled", "?c", "PROCESSITE"), _e("machine-in-state", "?m", "IDLE")),
                   (2, 2), 2.0),
    )
    start_promises = [PromiseSpec("machine-in-state", ("?m", "READY"), False, k.ready_offset)]
    if k.filled_offset is not None:
        start_promises.append(PromiseSpec("machine-in-state", ("?m", "FILLED"), False, k.filled_offset))
    start_plan = [("start-machine", ("?m",))]
    if k.start_then_move:
        start_plan.append(("move", ("?r", "BASE", "M1-OUTPUT")))
    start = GoalClassSpec(
        "START-MACHINE", "START-MACHINE", (("?r", "robot"), ("?m", "machine")),
        "(and (can-start ?r) (machine-in-state ?m FILLED))", None, 0, ("?m",),
        tuple(start_promises), (PlanSpec(tuple(start_plan)),), constants=(("?m", "M1"),))
    clean = GoalClassSpec(
        "CLEAN-MACHINE", "CLEAN-MACHINE", (("?r", "robot"), ("?m", "machine"), ("?c", "container")),
        "(and (can-clean ?r) (robot-carries ?r ?c) (container-can-be-filled ?c) (machine-in-state ?m READY))",
        "(and (container-filled ?c PROCESSITE) (robot-at ?r BASE))", k.clean_lookahead,
        ("?m", "?c") if k.clean_needs_machine else ("?c",),
        (PromiseSpec("machine-in-state", ("?m", "IDLE"), False, k.idle_offset),),
        (PlanSpec((("move", ("?r", "BASE", "M1-OUTPUT")), ("collect-processite", ("?r", "?m", "?c")),
                   ("move", ("?r", "M1-OUTPUT", "BASE")))),), constants=(("?m", "M1"),))
    agents = tuple(AgentSpec(r, r, (("robot-carries", (r, conts[r])),), may_stall=r in k.may_stall)
                   for r in k.robots)
    shared = tuple([("robot-at", (r, "BASE")) for r in k.robots]
                   + [("container-can-be-filled", (c,)) for c in conts.values()]
                   + [("machine-in-state", ("M1", "FILLED"))])
    static = tuple([("can-start", (r,)) for r in k.starters] + [("can-clean", (r,)) for r in k.cleaners])
    objects = {"robot": k.robots, "container": tuple(conts.values()), "location": ("BASE", "M1-OUTPUT"),
               "machine": ("M1",), "machine-state": ("IDLE", "FILLED", "READY"), "material": ("PROCESSITE",)}
    return ScenarioSpec(name, objects, preds, actions, (start, clean), agents, shared, static,
                        k.end, k.options,
                        horizon=400, source=f"catalogue:{name}")


@dataclass(frozen=True)
class Entry:
    name: str
    description: str
    knobs: Mini
    expected: dict[str, str]
    depth: int = 40
    planted: str | None = None   # which property the planted bug is for
    slow: bool = False           # more than a minute of BMC: run with -m slow

    def scenario(self) -> Scenario:
        return compile_scenario(mini_spec(self.name, self.knobs))


def _holds(**violated: str) -> dict[str, str]:
    out = {p: "holds" for p in ALL}
    out.update(violated)
    return out


def _bug(**flags: bool) -> Options:
    return Options(**flags)


CATALOGUE: tuple[Entry, ...] = (
    Entry("scenario1", "one robot, no promises: StartMachine, then CleanMachine",
          Mini(robots=("WALL-E",), starters=("WALL-E",), cleaners=("WALL-E",), clean_lookahead=0),
          _holds()),
    Entry("scenario2", "two robots, no promises: both formulate StartMachine on M1, one is rejected. "
          "Per-mutex locks: both StartMachines can each win one of PROMISE-M1 and M1, a wait-for "
          "cycle until both are rejected (promise_graph_acyclic violated; atomic locks: holds)",
          Mini(starters=("WALL-E", "R2D2"), cleaners=("WALL-E", "R2D2"), clean_lookahead=0),
          _holds(promise_graph_acyclic="violated"), depth=30, slow=True),
    Entry("scenario3", "two robots, promises: R2D2 formulates CleanMachine from WALL-E's READY "
          "promise; its collect waits in a pending action", Mini(), _holds()),
    Entry("scenario4", "two robots, promises, failed handover: CleanMachine needs M1; WALL-E stalls "
          "holding M1; R2D2's pending collect times out after 30 s and its goal fails. "
          "Per-mutex locks: both StartMachines can each win one of PROMISE-M1 and M1, a wait-for "
          "cycle until both are rejected (promise_graph_acyclic violated; atomic locks: holds)",
          Mini(starters=("WALL-E", "R2D2"), clean_needs_machine=True, may_stall=("WALL-E",),
               options=Options(pending_timeout=30)), _holds(promise_graph_acyclic="violated"),
          depth=25, slow=True),
    Entry("bug-promises-at-formulation", "planted: promises issued at formulation instead of dispatch",
          Mini(clean_needs_machine=True, options=_bug(bug_promises_at_formulation=True)),
          _holds(promise_graph_acyclic="violated"), depth=12, planted="promise_graph_acyclic"),
    Entry("bug-no-timeout-promiser-fails", "planted: no pending timeout while the promising goal "
          "fails (WALL-E stalls, as Xenonite ships without timeouts): the dependent waits forever, "
          "and breaks its own promise (M1 IDLE at 40) too. "
          "Per-mutex locks: both StartMachines can each win one of PROMISE-M1 and M1, a wait-for "
          "cycle until both are rejected (promise_graph_acyclic violated; atomic locks: holds)",
          Mini(starters=("WALL-E", "R2D2"), clean_needs_machine=True, may_stall=("WALL-E",)),
          _holds(deadlock_freedom="violated", promises_kept="violated",
                 promises_achieved="violated", promise_graph_acyclic="violated"), depth=25,
          planted="deadlock_freedom", slow=True),
    Entry("bug-timeout-shorter-than-promise", "planted: a pending timeout (2 s) shorter than the "
          "promised wait (READY promised 10 s after formulation)",
          Mini(move_duration=1, options=Options(pending_timeout=2)),
          _holds(timeout_soundness="violated"), depth=25, planted="timeout_soundness"),
    Entry("bug-take-delayed-resource", "planted: the dependent goal takes M1 instead of waiting for "
          "the PROMISE-M1 handover", Mini(clean_needs_machine=True, options=_bug(bug_take_delayed_resource=True)),
          _holds(resources_held_exclusively="violated"), depth=20, planted="resources_held_exclusively"),
    Entry("bug-lock-kept-on-failure", "planted: a failed goal's locks are not released",
          Mini(start_may_fail=True, options=Options(pending_timeout=30, bug_keep_locks_on_failure=True)),
          _holds(timeout_soundness="violated"), depth=20, planted="timeout_soundness"),
    Entry("bug-promise-kept-on-failure", "planted: a failed goal's promises are not withdrawn",
          Mini(start_may_fail=True, options=Options(pending_timeout=30, bug_keep_promises_on_failure=True)),
          _holds(timeout_soundness="violated"), depth=20,
          planted="timeout_soundness"),
    Entry("bug-reject-to-formulated", "planted: a rejected goal jumps back to FORMULATED. With "
          "per-mutex locks (the default) both StartMachines can each win one of PROMISE-M1 and M1: "
          "a wait-for cycle until both are rejected (promise_graph_acyclic; atomic locks: holds)",
          Mini(starters=("WALL-E", "R2D2"), cleaners=("WALL-E", "R2D2"), clean_lookahead=0,
               options=_bug(bug_reject_to_formulated=True)),
          _holds(lifecycle_legal="violated", promise_graph_acyclic="violated"), depth=12,
          planted="lifecycle_legal"),
    Entry("promise-late", "StartMachine promises READY 2 s after formulation, but start-machine "
          "takes 4 s (depth 14: per-mutex locks take two answer steps more than atomic ones)",
          Mini(ready_offset=2), _holds(promises_kept="violated", promises_achieved="violated"),
          depth=14,
          planted="promises_kept"),
    Entry("mutual-rejection", "two robots may start M1 (no cleaner). Per-mutex locks: each "
          "StartMachine asks for PROMISE-M1 and M1, WALL-E wins one and R2D2 the other, both "
          "are rejected, release what they won, and reformulate 2 s later to do the same "
          "again: tests/test_mutual_rejection.py finds (by BFS) and replays a trace in which "
          "M1 is still FILLED after three such rounds. It is a livelock forever only if the "
          "answers keep interleaving that way in every round, which a safety check cannot "
          "state: that needs the liveness properties (under a fairness assumption on the "
          "answers) of a later issue. Atomic locks cannot show it: one goal takes both",
          Mini(starters=("WALL-E", "R2D2"), cleaners=()),
          _holds(promise_graph_acyclic="violated"), depth=12),
    Entry("promise-of-the-present", "planted: StartMachine also promises M1 FILLED at +0, i.e. "
          "what already holds when it is made. promises_kept holds (FILLED is in effect at the "
          "valid-at); promises_achieved is violated: the literal is never in effect after the "
          "promise was made and no later than its valid-at",
          Mini(filled_offset=0), _holds(promises_achieved="violated"), depth=14,
          planted="promises_achieved"),
    Entry("promise-consumed-early", "planted: StartMachine moves its robot after starting M1, "
          "so R2D2's collect turns READY into IDLE (t=9) before WALL-E's READY@10 is judged; "
          "the mission ends when WALL-E arrives (t=11). "
          "promises_achieved holds (READY was in effect in between); promises_kept is violated: "
          "the issue's early READY that the kept reading counts as broken",
          Mini(start_then_move=True, end="(robot-at WALL-E M1-OUTPUT)"),
          _holds(promises_kept="violated"), depth=30),
)


def entry(name: str) -> Entry:
    for e in CATALOGUE:
        if e.name == name:
            return e
    raise InputError(f"unknown scenario '{name}'; expected xenonite or one of: "
                     + ", ".join(e.name for e in CATALOGUE), source="command line")
