"""The mutual-rejection catalogue entry: with per-mutex locks two robots that each win one of
PROMISE-M1 and M1 are both rejected, release, and may do the same again.  A breadth-first
search over the executive finds a trace in which no StartMachine is dispatched up to
t = 2·ROUNDS (every round a mutual rejection); the trace replays on the executive and every
one of the encoding's transitions agrees.  With atomic locks the same search finds none: one goal takes both.

A livelock *forever* is a liveness property (later issue): this is a finite witness only.
"""
from __future__ import annotations

from dataclasses import replace

import z3

from promisecheck.encodings.layout import encode_state, state_equals
from promisecheck.encodings.transition import Encoding
from promisecheck.model.executive import initial_state, successors
from promisecheck.model.scenario import Scenario, compile_scenario
from promisecheck.model.state import Mode, State, Step
from promisecheck.proofs.trace import replay
from promisecheck.scenarios.catalogue import entry

ROUNDS = 3
FILLED = ("machine-in-state", ("M1", "FILLED"))


def _scenario(locks: str) -> Scenario:
    spec = entry("mutual-rejection").scenario().spec
    return compile_scenario(replace(spec, options=replace(spec.options, locks=locks)))


def _no_progress(s: State) -> bool:
    """M1 is FILLED and no StartMachine has been dispatched."""
    return FILLED in s.shared_facts and not any(
        ag.goal is not None and ag.goal.mode == Mode.DISPATCHED for ag in s.agents)


def _stuck_for_rounds(s: State) -> bool:
    return s.now >= 2 * ROUNDS and _no_progress(s)


def bfs_trace(scn: Scenario, max_states: int = 200_000) -> list[Step] | None:
    """The shortest step sequence to a state without progress at t ≥ 2·ROUNDS, or None.
    Only states without progress are expanded: once a goal is dispatched the search has lost."""
    start = initial_state(scn)
    parent: dict[State, tuple[State, Step] | None] = {start: None}
    front = [start]
    while front and len(parent) < max_states:
        nxt = []
        for s in front:
            for st, s2 in successors(scn, s):
                if s2 in parent or not _no_progress(s2):
                    continue
                parent[s2] = (s, st)
                if _stuck_for_rounds(s2):
                    return _path(parent, s2)
                nxt.append(s2)
        front = nxt
    return None


def _path(parent: dict, s: State) -> list[Step]:
    out = []
    while parent[s] is not None:
        s, st = parent[s]
        out.append(st)
    return out[::-1]


def test_bfs_finds_rounds_of_mutual_rejection_and_it_replays() -> None:
    scn = _scenario("per-mutex")
    steps = bfs_trace(scn)
    assert steps is not None, "no mutual-rejection trace found"
    rep = replay(scn, steps)
    assert rep.mismatch is None, rep.mismatch
    assert _stuck_for_rounds(rep.states[-1]), rep.states[-1].now
    rejections = [st.agent for st in steps if st.name == "release_on_reject"]
    assert rejections.count(0) >= ROUNDS and rejections.count(1) >= ROUNDS, rejections
    assert not any(st.name == "dispatch_goal" for st in steps), [st.label() for st in steps]
    enc = Encoding(scn)
    solver = z3.SolverFor("QF_BV")
    for i, (s, st, s2) in enumerate(zip(rep.states, steps, rep.states[1:])):
        with solver:
            solver.add(state_equals(enc.sv(i), encode_state(enc.lay, s)),
                       state_equals(enc.sv(i + 1), encode_state(enc.lay, s2)),
                       enc.step_equals(i, st), enc.transition(i))
            assert solver.check() == z3.sat, (i, st.label())


def test_atomic_locks_cannot_reject_both() -> None:
    """The check can fail: under the atomic abstraction the search exhausts without a trace."""
    assert bfs_trace(_scenario("atomic")) is None
