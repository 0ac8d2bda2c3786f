"""The one replay: run labelled steps on the executive from the scenario's initial state and
compare every state, 0 included, with what a counterexample or a trace file says it is.

Every engine reports a violation only after its trace came through here: BMC compares with
the states decoded from the z3 model, BFS with the explored path, `replay` with the ITF states.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Sequence

from promisecheck.model.errors import PromisecheckError
from promisecheck.model.executive import apply_step, initial_state
from promisecheck.model.scenario import Scenario
from promisecheck.model.state import State, Step

Compare = Callable[[int, State], "str | None"]
"""compare(i, state): None when state i of the replay is what the caller expected, else why not."""


@dataclass
class Replay:
    """The states and steps replayed so far; `mismatch` says where and why the replay stopped."""
    states: list[State]
    steps: list[Step]
    mismatch: str | None = None


def replay_steps(scn: Scenario, steps: Sequence[Step], compare: Compare | None = None) -> Replay:
    """Apply `steps` from `initial_state(scn)`, calling `compare` on every state 0..n.  A step
    that is not enabled, or a state `compare` rejects, ends the replay with a mismatch (it is
    reported, not raised)."""
    s = initial_state(scn)
    out = Replay([s], [])
    why = compare(0, s) if compare else None
    if why:
        out.mismatch = f"state 0 (initial): {why}"
        return out
    for i, st in enumerate(steps):
        try:
            s = apply_step(scn, s, st)
        except (PromisecheckError, KeyError, TypeError, ValueError, IndexError) as exc:
            out.mismatch = f"step {i} {st.name} does not replay: {exc}"
            return out
        out.states.append(s)
        out.steps.append(st)
        why = compare(i + 1, s) if compare else None
        if why:
            out.mismatch = f"state {i + 1} after step {i} {st.name}: {why}"
            return out
    return out


def expect_states(want: Sequence[State], what: str) -> Compare:
    """A compare hook: state i must equal want[i] (`what` names where `want` came from)."""
    def compare(i: int, s: State) -> str | None:
        if i >= len(want):
            return f"{what} has no state {i}"
        return None if s == want[i] else f"differs from {what}"
    return compare


__all__ = ["Replay", "Compare", "replay_steps", "expect_states"]
