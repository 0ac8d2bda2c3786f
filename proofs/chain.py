"""Fewer transitions per mission: BMC over rounds of chained steps (an experiment: `chained_bmc`
from Python and benchmarks/bmc_rounds.py; `check` does not offer it, docs/results.md says why).

One transition of the plain encoding is one executive step, so a mission of about a thousand
steps is a thousand transitions deep.  Here one transition is a *round*: a fixed sequence of
sub-steps, one per *lane*, each either skipped or one real step of that lane.  A lane is the
steps of one agent (`Encoding.lane_transition`), or the system's own steps (end_scenario,
advance_time); the default round is every agent's lane in order, then the system's.  This is
the relaxed ∃-step idea of SAT planning (Wehrle and Rintanen, ICAPS 2007): several actions
in one time step, in a fixed order, each applied to the state the previous one left.  Unlike
∃-step semantics proper it needs no independence argument, because a round *is* a sequence
of real steps; the executive replays it step by step like any other trace.

What depth k means here.  k rounds cover every path of at most k steps (each round may take
just one of its sub-steps), and every path of up to k · |round| steps whose steps fall into
k rounds in lane order.  Every state in the middle of a round is also the end of a round
(skip the rest), so the state claims are judged at the ends of rounds only and miss nothing;
a step claim is judged on every sub-step taken.  Only one lane advances time, so the states
of k rounds lie within the horizon of k steps and the bit widths stay those of plain BMC at
depth k.  A verdict "no counterexample up to depth k" therefore says *k rounds*, and the
report says so (`DEPTH_NOTE`).

A counterexample is decoded sub-step by sub-step, the skipped ones left out, and confirmed on
the executive (ScenarioSystem's replay), so it is reported with its length in steps.
"""
from __future__ import annotations

from typing import Any, Callable, Sequence

import z3

from promisecheck.encodings.formula_z3 import z3_any
from promisecheck.encodings.layout import decode_state, horizon_for_depth, model_values
from promisecheck.model.errors import PromisecheckError
from promisecheck.model.scenario import Scenario
from promisecheck.proofs.system import ScenarioSystem
from promisecheck.proofs.verdict import VIOLATED, Counterexample, Progress, Verdict
from promisecheck.properties.claims import PROPERTIES, claims_of, needs_monitors

Lane = int | None
"""An agent's index, or None: the system's steps (end_scenario, advance_time)."""


def default_round(n_agents: int, repeat: int = 1) -> tuple[Lane, ...]:
    """Every agent's lane `repeat` times in order, then the system's lane (once: time
    advances at most once per round)."""
    if repeat < 1:
        raise PromisecheckError(f"a round needs each agent's lane at least once, not {repeat}")
    return tuple(a for _ in range(repeat) for a in range(n_agents)) + (None,)


def lane_name(scn: Scenario, lane: Lane) -> str:
    return "system" if lane is None else scn.agents[lane]


def round_text(scn: Scenario, lanes: Sequence[Lane]) -> str:
    return ", ".join(lane_name(scn, x) for x in lanes)


class ChainedSystem:
    """A ScenarioSystem seen in rounds: state i is the plain encoding's state i · |round|,
    transition i the round's sub-steps from it (a SymbolicSystem for proofs/bmc.py)."""

    def __init__(self, base: ScenarioSystem, lanes: Sequence[Lane]) -> None:
        if not lanes or list(lanes).count(None) != 1:
            raise PromisecheckError("a round has exactly one system lane (time advances in it)")
        n = len(base.scn.agents)
        bad = [x for x in lanes if x is not None and not 0 <= x < n]
        if bad:
            raise PromisecheckError(f"no agent {bad[0]} in a scenario of {n} agents")
        self.base, self.lanes, self.m = base, tuple(lanes), len(lanes)
        self.scn = base.scn
        self._trans: dict[int, z3.BoolRef] = {}

    @property
    def enc(self):
        return self.base.enc

    def sub(self, i: int, j: int) -> int:
        """The plain encoding's index of sub-step j of round i."""
        return i * self.m + j

    def idle(self, t: int) -> z3.BoolRef:
        """Sub-step t (plain index) is skipped: its state is the one before."""
        return z3.Bool(f"idle@{t}")

    # ---------------------------------------------------------------- SymbolicSystem
    def state_vars(self, i: int) -> Any:
        return self.enc.sv(self.sub(i, 0))

    def vars_of(self, i: int) -> list[z3.ExprRef]:
        return list(self.enc.sv(self.sub(i, 0)).all_vars().values())

    def step_vars(self, i: int) -> list[z3.ExprRef]:
        """Everything of round i but its first state: the selectors, skip flags and the states
        in the middle (what a decoder of another solver's values needs)."""
        out: list[z3.ExprRef] = []
        for j in range(self.m):
            t = self.sub(i, j)
            out += list(self.enc.sel(t).fields()) + [self.idle(t)]
            if j + 1 < self.m:
                out += list(self.enc.sv(t + 1).all_vars().values())
        return out

    def init(self) -> z3.BoolRef:
        return self.base.init()

    def trans(self, i: int) -> z3.BoolRef:
        if i not in self._trans:
            parts = []
            for j, lane in enumerate(self.lanes):
                t = self.sub(i, j)
                v, w = self.enc.sv(t).all_vars(), self.enc.sv(t + 1).all_vars()
                same = z3.And([w[name] == v[name] for name in w])
                parts.append(z3.If(self.idle(t), same, self.enc.lane_transition(t, lane)))
            self._trans[i] = z3.And(parts)
        return self._trans[i]

    def bad(self, name: str, kind: str, i: int) -> z3.BoolRef | None:
        claims = [c for c in claims_of(name) if c.kind == kind]
        if not claims:
            return None
        if kind == "state":
            return z3_any([c.at(self.enc, self.sub(i, 0)) for c in claims])
        return z3.Or([z3.And(z3.Not(self.idle(t)), z3_any([c.at(self.enc, t) for c in claims]))
                      for t in (self.sub(i, j) for j in range(self.m))])

    def taken(self, model: z3.ModelRef, upto: int) -> list[int]:
        """The plain indices below `upto` whose sub-step the model takes."""
        return [t for t in range(upto)
                if not z3.is_true(model.eval(self.idle(t), model_completion=True))]

    def counterexample(self, model: z3.ModelRef, name: str, kind: str, i: int
                       ) -> Counterexample | str:
        """The taken sub-steps up to the violation, decoded and replayed on the executive."""
        if kind == "state":
            end = self.sub(i, 0)
        else:
            claims = [c for c in claims_of(name) if c.kind == kind]
            hits = [t for t in (self.sub(i, j) for j in range(self.m))
                    if z3.is_true(model.eval(z3.And(z3.Not(self.idle(t)),
                                                    z3_any([c.at(self.enc, t) for c in claims])),
                                             model_completion=True))]
            if not hits:
                return "the model takes no sub-step of the round that violates the claim"
            end = hits[0] + 1
        taken = self.taken(model, end)
        enc = self.enc
        try:
            steps = [enc.decode_step(model, t) for t in taken]
            states = [decode_state(enc.lay, model_values(enc.sv(t), model))
                      for t in [0] + [t + 1 for t in taken]]
        except (PromisecheckError, ValueError, KeyError, IndexError) as exc:
            return f"the model does not decode to executive steps and states: {exc}"
        return self.base._confirm(name, kind, steps, states, "the state the encoding decodes")


DEPTH_NOTE = ("depth counts rounds of {round}: every path of up to {k} steps, and of up to "
              "{steps} in that order")


def chained_bmc(scn: Scenario, properties: tuple[str, ...] = PROPERTIES, depth: int = 20,
                budget: float | None = None, progress: Callable[[Progress], None] | None = None,
                solver: str = "incremental-bv", repeat: int = 1,
                lanes: Sequence[Lane] | None = None) -> dict[str, Verdict]:
    """BMC over rounds (bmc_system on a ChainedSystem).  `depth` counts rounds; a verdict
    without a violation says what its depth covers (DEPTH_NOTE)."""
    from promisecheck.proofs.bmc import bmc_system, build_watch
    lanes = tuple(lanes) if lanes is not None else default_round(len(scn.agents), repeat)
    base = ScenarioSystem(scn, horizon_for_depth(scn, depth), build_watch(budget, progress),
                          monitors=needs_monitors(properties))
    system = ChainedSystem(base, lanes)
    out = bmc_system(system, properties, depth, budget, progress, solver)
    for v in out.values():
        if v.status != VIOLATED and v.depth >= 0:
            note = DEPTH_NOTE.format(round=round_text(scn, lanes), k=v.depth,
                                     steps=v.depth * len(lanes))
            v.reason = f"{v.reason}; {note}" if v.reason else note
    return out


__all__ = ["ChainedSystem", "chained_bmc", "default_round", "Lane", "DEPTH_NOTE", "round_text"]
