"""Time relative to now: the explicit search over states that differ only in when they happen.

Why.  Under per-mutex locks most catalogue entries livelock: two goals ask, each is rejected,
both are reformulated, a second later the same again.  Every round is a new concrete state,
because `now` and the times stored with it (formulation, dispatch, waiting since, cycle start)
grow, so the explicit search never runs out of states and "proved" is out of its reach
(docs/results.md, "The whole catalogue").  The executive compares a stored time only with now
plus a constant (a timeout, an offset, a lookahead, a duration, the reformulation wait, the
latency) or with another stored time; so two states that agree on everything but a common
shift of all their times behave alike, and a time further in the past than every such constant
matters only through its order among the other old times.

What.  model/abstraction.py `shifted_state` is that quotient, as a State the executive runs
on: every time is shifted so that now is `base` (a constant above every window), a time
within `window` seconds of now keeps its exact distance, and the older ones keep only their
order.  The window is the liveness search's cap (model/abstraction.py `time_cap`: the largest
constant a guard compares a time difference with, plus one).  `RelativeTimeSystem` is an explicit
system (proofs/system.py) over canonical states: its successors are the executive's from a
canonical state, canonicalized; claims are evaluated on canonical states.  The search needs
nothing else; when the set of canonical states closes, it stops.

Why it is sound, whether or not the argument above is right.  Nothing rests on the argument:
- A violation is a path of canonical states.  `confirm` rebuilds it from time 0 on the
  executive — at each step a concrete successor whose canonical state is the next one on the
  path — and hands that concrete trace to the one replay (proofs/replay.py), which evaluates the
  claim again.  If no concrete successor matches, the counterexample is rejected (unknown).
- "Proved" needs the certificate of proofs/explicit.py `certify_closed`, over
  `HorizonSystem` (every state up to the encoding's exact range): I is the disjunction over
  the canonical states c of `state_is(c)` — c's non-time variables equal, each of its times
  at its exact distance from now, the old ones at least window + 1 seconds back and in c's
  order.  z3 and then Yices 2 must show init ⇒ I, I ∧ T ⇒ I′ and I ⇒ P on the encoding, so
  if shifting or forgetting old times changed anything the executive or the encoding does,
  I ∧ T ⇒ I′ fails and the verdict stays open, with the solver's reason.
"""
from __future__ import annotations

from typing import Any, Callable, Sequence

import z3

from promisecheck.encodings.layout import (
    MONITOR_PREFIX,
    coerce_cached,
    conjunction,
    encode_state,
    equals,
)
from promisecheck.model.abstraction import MAX_OLD, mapped_times, shifted_state, time_cap
from promisecheck.model.errors import PromisecheckError
from promisecheck.model.scenario import Scenario
from promisecheck.model.state import State
from promisecheck.proofs.system import HorizonSystem, ScenarioSystem, without_achieved
from promisecheck.proofs.verdict import Counterexample


class RelativeTimeSystem:
    """The explicit system of canonical states (module docstring), with the symbolic side of
    `HorizonSystem` for the certificate.  `scn` is the Scenario (the engines read it)."""

    def __init__(self, scn: Scenario, horizon: int | None = None, monitors: bool = True) -> None:
        self.scn = scn
        self.window = time_cap(scn)
        self.base = self.window + MAX_OLD + 1
        self.monitors = monitors
        self.concrete = ScenarioSystem(scn, monitors=monitors)
        self.symbolic = HorizonSystem(scn, horizon, monitors=monitors)

    def canon(self, s: State) -> State:
        """The shifted state; without the monitors (the cone of influence of properties that
        do not read promises_achieved's history), also without that history."""
        if not self.monitors:
            s = without_achieved(s)
        return shifted_state(s, self.window, self.base)

    # ---------------------------------------------------------------- explicit
    def initial(self) -> State:
        return self.canon(self.concrete.initial())

    def successors(self, s: State) -> list[tuple[Any, State]]:
        return [(step, self.canon(v)) for step, v in self.concrete.successors(s)]

    def violation(self, name: str, kind: str, states: Sequence[Any], steps: Sequence[Any],
                  i: int) -> str | None:
        """A step claim compares the times of both ends (a promise's valid-at passed between
        now and now′), so it is judged on the step's concrete end in the frame of its start,
        not on the successor's shifted state, whose times count from its own now."""
        if kind == "step":
            states = list(states)
            states[i + 1] = self.concrete.apply(states[i], steps[i])
        return self.concrete.violation(name, kind, states, steps, i)

    def confirm(self, name: str, kind: str, steps: Sequence[Any], states: Sequence[Any]
                ) -> Counterexample | str:
        """Rebuild the canonical path from time 0 on the executive, then replay it."""
        path = self.concretize(steps, states)
        if isinstance(path, str):
            return path
        concrete_steps, concrete_states = path
        return self.concrete.confirm(name, kind, concrete_steps, concrete_states)

    def concretize(self, steps: Sequence[Any], states: Sequence[State]
                   ) -> tuple[list[Any], list[State]] | str:
        """A concrete path from the initial state whose canonical states are `states`, taking
        at each position a successor by the same kind of step of the same agent."""
        x = self.concrete.initial()
        if self.canon(x) != states[0]:
            return "the path does not start in the initial state"
        out_steps, out_states = [], [x]
        for i, (step, want) in enumerate(zip(steps, states[1:])):
            match = next(((st, y) for st, y in self.concrete.successors(x)
                          if st.name == step.name and st.agent == step.agent
                          and self.canon(y) == want), None)
            if match is None:
                return (f"step {i + 1} ({step.label(self.scn.agents)}) has no concrete "
                        f"counterpart at t={x.now}: the time abstraction does not hold here")
            out_steps.append(match[0])
            out_states.append(match[1])
            x = match[1]
        return out_steps, out_states

    # ---------------------------------------------------------------- reduction
    def enabled(self, s: Any) -> list[Any]:
        return self.concrete.enabled(s)

    def apply(self, s: Any, step: Any) -> Any:
        return self.canon(self.concrete.apply(s, step))

    def independent(self, s: Any, x: Any, y: Any) -> bool:
        return self.concrete.independent(s, x, y)

    def independence(self, s: Any) -> Callable[[Any, Any], bool]:
        return self.concrete.independence(s)

    # ---------------------------------------------------------------- symbolic (certificate)
    @property
    def horizon(self) -> int:
        return self.symbolic.horizon

    abstraction = "times relative to now"
    """Marks the system as an abstraction: proofs/explicit.py reports its uncertified
    "no violation" as unknown."""

    @property
    def proof_scope(self) -> str:
        """What a certified closure of canonical states proves (appended to its reason)."""
        return (f", with times relative to now (exact within {self.window} s), for every "
                f"state up to time {self.horizon} (HorizonSystem)")

    def state_vars(self, i: int) -> Any:
        return self.symbolic.state_vars(i)

    def init(self) -> z3.BoolRef:
        return self.symbolic.init()

    def trans(self, i: int) -> z3.BoolRef:
        return self.symbolic.trans(i)

    def bad(self, name: str, kind: str, i: int) -> z3.BoolRef | None:
        return self.symbolic.bad(name, kind, i)

    def visited_state(self, model: z3.ModelRef, i: int) -> State | None:
        """State i of a model, shifted (proofs/explicit.py's certificate looks it up)."""
        s = self.symbolic.visited_state(model, i)
        try:
            return None if s is None else self.canon(s)
        except PromisecheckError:
            return None

    def state_is(self, i: int, c: State) -> z3.BoolRef:
        """State i of the encoding is in c's class: every variable that is not a time of c
        equal to c's value; each time of c at c's distance from now; c's old times at least
        window + 1 seconds before now, in c's order."""
        enc = self.symbolic.enc
        lay, v = enc.lay, enc.sv(i)
        at, later = encode_state(lay, c), encode_state(lay, mapped_times(c, _plus_one))
        variables = v.all_vars()
        now = v.now
        width = now.size()
        out: list[z3.BoolRef] = [z3.ULE(now, z3.BitVecVal(self.horizon, width))]
        old: list[tuple[int, z3.ExprRef]] = []
        for name, var in variables.items():
            if name == "now" or name not in at or (not self.monitors
                                                   and name.startswith(MONITOR_PREFIX)):
                continue
            value = at[name]
            if later[name] == value:
                out.append(equals(var, coerce_cached(var, value)))
                continue
            d = value - c.now                   # a time of c: its distance from now
            if d >= -self.window:
                out.append(var == now + z3.BitVecVal(d % (1 << width), width))
                if d < 0:
                    out.append(z3.ULE(z3.BitVecVal(-d, width), now))
            else:
                old.append((value, var))
        if old:
            gap = z3.BitVecVal(self.window + 1, width)
            out += [z3.ULE(gap, now)] + [z3.ULE(var, now - gap) for _, var in old]
            old.sort(key=lambda p: p[0])
            for (va, a), (vb, b) in zip(old, old[1:]):
                out.append(a == b if va == vb else z3.ULT(a, b))
        return conjunction(out)


def _plus_one(t: int) -> int:
    return t if t == -1 else t + 1


__all__ = ["RelativeTimeSystem"]
