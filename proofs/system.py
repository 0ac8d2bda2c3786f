"""The transition systems the engines check, and the one adapter from a Scenario.

BMC (proofs/bmc.py) needs a `SymbolicSystem`: z3 terms for the initial states, the
transition from state i to i + 1, and per property the bad-state term at state i and the
bad-step term on transition i; plus a hook that turns a model into a counterexample the
reference semantics confirms, or says why it does not.  BFS (proofs/explicit.py) needs an
`ExplicitSystem`: the initial state, the labelled successors of a state, the concrete
violation check, and the same confirmation hook for the path it found.  A system that offers
both, and `state_is`, lets BFS certify "proved" on the symbolic side.

`ScenarioSystem` builds all of it from a Scenario: the z3 Encoding, the claims
(properties/claims.py), the executive and the one replay (proofs/replay.py).  The engines
know nothing else, so each is also tested on tiny hand-written systems (tests/test_engines.py).
"""
from __future__ import annotations

from dataclasses import replace
from typing import Any, Callable, Hashable, Protocol, Sequence

import z3

from promisecheck.encodings.formula_z3 import z3_any
from promisecheck.encodings.layout import (
    decode_state,
    encode_state,
    model_values,
    state_equals,
)
from promisecheck.encodings.transition import Encoding
from promisecheck.model.errors import PromisecheckError
from promisecheck.model.executive import apply_step, enabled_steps, initial_state, successors
from promisecheck.model.independence import independent, independent_info, step_info
from promisecheck.model.scenario import Scenario
from promisecheck.model.state import State
from promisecheck.proofs.replay import expect_states, replay_steps
from promisecheck.proofs.verdict import Counterexample
from promisecheck.properties.claims import claims_of, violation_at

KINDS = ("state", "step")
"""A claim is on a state ("state": bad-state term at state i) or on a transition ("step":
bad-step term on transition i, from state i to state i + 1)."""


class SymbolicSystem(Protocol):
    """What BMC unrolls: init(0) ∧ trans(0) ∧ … ∧ trans(k-1), and asks bad(…) of it."""

    def state_vars(self, i: int) -> Any:
        """The variables of state i (whatever `state_is` and the decoder read)."""

    def init(self) -> z3.BoolRef:
        """The initial-state predicate over `state_vars(0)`."""

    def trans(self, i: int) -> z3.BoolRef:
        """One transition from state i to state i + 1."""

    def bad(self, name: str, kind: str, i: int) -> z3.BoolRef | None:
        """Property `name` violated at state i ("state") or on transition i ("step"); None
        when the property has no claim of that kind."""

    def counterexample(self, model: z3.ModelRef, name: str, kind: str, i: int
                       ) -> Counterexample | str:
        """The model's path of i ("state") or i + 1 ("step") transitions as a counterexample
        the reference semantics confirms, or why it is rejected."""


class ExplicitSystem(Protocol):
    """What BFS explores: states are hashable, steps are labels."""

    def initial(self) -> Hashable:
        """The one initial state."""

    def successors(self, s: Any) -> list[tuple[Any, Any]]:
        """Every (step, next state) enabled in `s`."""

    def violation(self, name: str, kind: str, states: Sequence[Any], steps: Sequence[Any],
                  i: int) -> str | None:
        """The concrete message of `name`'s `kind` claim at position i of the path, or None."""

    def confirm(self, name: str, kind: str, steps: Sequence[Any], states: Sequence[Any]
                ) -> Counterexample | str:
        """Replay `steps` independently; a counterexample ending in the violation, or why not."""


def bad_or_false(system: SymbolicSystem, name: str, kind: str, i: int) -> z3.BoolRef:
    """`system.bad(name, kind, i)`, or False when the property has no claim of that kind."""
    bad = system.bad(name, kind, i)
    return z3.BoolVal(False) if bad is None else bad


class ScenarioSystem:
    """A Scenario as both kinds of system: the executive for BFS and replay, the z3 encoding
    (built on first use, so BFS runs on scenarios the encoding does not cover) for BMC."""

    def __init__(self, scn: Scenario, max_now: int | None = None,
                 on_build: Callable[[str, int, int], None] | None = None,
                 monitors: bool = True) -> None:
        """`max_now`: the latest time of a state the encoding must hold exactly (the engines
        pass horizon_for_depth); `on_build` is the encoding's build-progress callback;
        `monitors=False`: the encoding without the promises_achieved history variables'
        updates (Encoding.monitors), for properties outside their cone; a decoded model's
        `achieved` fields then mean nothing, and the replay compares states without them."""
        self.scn = scn
        self.max_now, self.on_build, self.monitors = max_now, on_build, monitors
        self._enc: Encoding | None = None

    @property
    def enc(self) -> Encoding:
        if self._enc is None:
            self._enc = Encoding(self.scn, self.max_now, self.on_build, self.monitors)
        return self._enc

    def with_monitors(self) -> "ScenarioSystem":
        """This system with the monitors' updates (itself when it has them): what a proof
        over the cone of influence is re-checked against."""
        return self if self.monitors else ScenarioSystem(self.scn, self.max_now)

    # ---------------------------------------------------------------- symbolic
    def state_vars(self, i: int) -> Any:
        return self.enc.sv(i)

    def vars_of(self, i: int) -> list[z3.ExprRef]:
        """Every variable of state i, in declaration order (the same for every i)."""
        return list(self.enc.sv(i).all_vars().values())

    def step_vars(self, i: int) -> list[z3.ExprRef]:
        """The selector of transition i."""
        return list(self.enc.sel(i).fields())

    def init(self) -> z3.BoolRef:
        return self.enc.init(self.enc.sv(0))

    def trans(self, i: int) -> z3.BoolRef:
        return self.enc.transition(i)

    def bad(self, name: str, kind: str, i: int) -> z3.BoolRef | None:
        terms = [c.at(self.enc, i) for c in claims_of(name) if c.kind == kind]
        return z3_any(terms) if terms else None

    def state_is(self, i: int, s: Any) -> z3.BoolRef:
        """State i of the encoding is the executive state `s`."""
        return state_equals(self.enc.sv(i), encode_state(self.enc.lay, s))

    def visited_state(self, model: z3.ModelRef, i: int) -> Any:
        """State i of a model as the explicit search would store it (a key for its graph),
        or None when it decodes to no executive state."""
        try:
            s = decode_state(self.enc.lay, model_values(self.enc.sv(i), model))
        except (PromisecheckError, ValueError, KeyError, IndexError):
            return None
        return s if self.monitors else without_achieved(s)

    def counterexample(self, model: z3.ModelRef, name: str, kind: str, i: int
                       ) -> Counterexample | str:
        """Decode the model's steps and states, then confirm them on the executive."""
        length = i + 1 if kind == "step" else i
        enc = self.enc
        try:
            steps = [enc.decode_step(model, t) for t in range(length)]
            states = [decode_state(enc.lay, model_values(enc.sv(t), model)) for t in range(length + 1)]
        except (PromisecheckError, ValueError, KeyError, IndexError) as exc:
            return f"the model does not decode to executive steps and states: {exc}"
        return self._confirm(name, kind, steps, states, "the state the encoding decodes")

    # ---------------------------------------------------------------- explicit
    def initial(self) -> Any:
        return initial_state(self.scn)

    def successors(self, s: Any) -> list[tuple[Any, Any]]:
        return successors(self.scn, s)

    # ---------------------------------------------------------------- reduction (proofs/por.py)
    def enabled(self, s: Any) -> list[Any]:
        return enabled_steps(self.scn, s)

    def apply(self, s: Any, step: Any) -> Any:
        return apply_step(self.scn, s, step)

    def independent(self, s: Any, x: Any, y: Any) -> bool:
        """x and y, both enabled in s, commute from s (model/independence.py)."""
        return independent(self.scn, s, x, y)

    def independence(self, s: Any) -> Callable[[Any, Any], bool]:
        """`independent` in s, each step's footprint computed once."""
        infos: dict[Any, tuple] = {}

        def info(st: Any) -> tuple:
            got = infos.get(st)
            if got is None:
                got = infos[st] = step_info(self.scn, s, st)
            return got
        return lambda x, y: independent_info(info(x), info(y))

    def violation(self, name: str, kind: str, states: Sequence[Any], steps: Sequence[Any],
                  i: int) -> str | None:
        return violation_at(self.scn, name, kind, list(states), list(steps), i)

    def confirm(self, name: str, kind: str, steps: Sequence[Any], states: Sequence[Any]
                ) -> Counterexample | str:
        return self._confirm(name, kind, steps, states, "the explored path")

    def _confirm(self, name: str, kind: str, steps: Sequence[Any], states: Sequence[Any],
                 what: str) -> Counterexample | str:
        """The one replay compares every state with `states`; then the claim must fire on
        the last state ("state") or the last step ("step") of the replayed trace."""
        if not self.monitors:
            states = [without_achieved(s) for s in states]
            want = expect_states(states, what)
            run = replay_steps(self.scn, steps, lambda i, s: want(i, without_achieved(s)))
        else:
            run = replay_steps(self.scn, steps, expect_states(states, what))
        if run.mismatch:
            return run.mismatch
        if len(run.states) != len(states):
            return f"{len(run.steps)} steps replayed for a path of {len(states)} states"
        at = len(run.steps) - 1 if kind == "step" else len(run.states) - 1
        msg = violation_at(self.scn, name, kind, run.states, run.steps, at)
        if msg is None:
            return "the executive does not confirm the violation on the replayed trace"
        return Counterexample(name, run.steps, run.states, msg)


def without_achieved(s: State) -> State:
    """The state with every goal's `achieved` history emptied (what an encoding without
    monitors determines)."""
    agents = tuple(ag if ag.goal is None or not ag.goal.achieved
                   else replace(ag, goal=replace(ag.goal, achieved=frozenset()))
                   for ag in s.agents)
    return s if agents == s.agents else replace(s, agents=agents)


class HorizonSystem(ScenarioSystem):
    """The ScenarioSystem restricted to states whose `now` is at most `horizon` (default: the
    encoding's `max_now`): every transition must end in such a state.

    The encoding is exact only up to `max_now` (encodings/layout.py `Widths`: every sum the
    transition computes from such a state fits below the "no time" value); past it, times
    wrap (an action started near the top of the range "ends" before it began).  BMC never
    goes there (the depth fixes the horizon); an unbounded prover over the plain system
    must reason about those wrapped states too, and every timing fact ("a dispatched goal
    finishes in a later second") fails in them.  This system drops them: a proof over it
    says the property holds in every state reachable through states of time ≤ horizon, for
    every depth — the executive's states past the horizon are refused by every engine
    alike.  It adds no variable and changes no step; replay and decoding are the
    ScenarioSystem's."""

    def __init__(self, scn: Scenario, horizon: int | None = None, monitors: bool = True) -> None:
        super().__init__(scn, monitors=monitors)
        self._horizon = horizon
        self._trans: dict[int, z3.BoolRef] = {}

    def with_monitors(self) -> "HorizonSystem":
        return self if self.monitors else HorizonSystem(self.scn, self._horizon)

    @property
    def horizon(self) -> int:
        """The latest `now` of a state of this system."""
        h = self.enc.w.max_now if self._horizon is None else self._horizon
        if not 0 <= h <= self.enc.w.max_now:
            raise PromisecheckError(f"horizon {h} is past the encoding's exact range "
                                    f"(0..{self.enc.w.max_now})")
        return h

    def trans(self, i: int) -> z3.BoolRef:
        if i not in self._trans:
            nxt = self.enc.sv(i + 1).now
            self._trans[i] = z3.And(self.enc.transition(i),
                                    z3.ULE(nxt, z3.BitVecVal(self.horizon, nxt.size())))
        return self._trans[i]


__all__ = ["SymbolicSystem", "ExplicitSystem", "ScenarioSystem", "HorizonSystem", "KINDS",
           "bad_or_false", "without_achieved"]
