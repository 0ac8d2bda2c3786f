"""Promises removed by their promiser (Options.promise_expiry, docs/semantics.md): a stalled
robot's promise stands after its valid-at for everyone under "by-promiser" and is gone under
"global", in the executive and in the encoding alike."""
from __future__ import annotations

from dataclasses import replace

import pytest
import z3

from promisecheck.encodings.layout import encode_state, state_equals
from promisecheck.encodings.transition import Encoding
from promisecheck.model.executive import apply_step, enabled_steps, initial_state, promises
from promisecheck.model.scenario import Scenario, compile_scenario
from promisecheck.model.state import Phase, State
from promisecheck.scenarios.catalogue import entry


def _scenario(expiry: str) -> Scenario:
    spec = entry("bug-no-timeout-promiser-fails").scenario().spec
    return compile_scenario(replace(spec, options=replace(spec.options, promise_expiry=expiry)))


def _stalled_past_valid_at(scn: Scenario) -> State:
    """WALL-E stalls as soon as it may; other steps in table order until READY@10 is past."""
    s = initial_state(scn)
    while s.now <= 10:
        steps = enabled_steps(scn, s)
        stall = [st for st in steps if st.name == "stall_agent" and st.agent == 0]
        s = apply_step(scn, s, (stall or steps)[0])
    assert s.agents[0].phase == Phase.STALLED, s.agents[0]
    return s


@pytest.mark.parametrize("expiry, stands", [("by-promiser", True), ("global", False)])
def test_a_stalled_promisers_promise_stands_only_by_promiser(expiry: str, stands: bool) -> None:
    scn = _scenario(expiry)
    s = _stalled_past_valid_at(scn)
    mine = [p for p in promises(scn, s) if p.goal.agent == 0]
    assert bool(mine) == stands and all(p.valid_at < s.now for p in mine), (expiry, mine, s.now)
    enc = Encoding(scn)
    v = enc.sv(0)
    present = z3.Or([p.present for p in enc.all_promises(v, 0)] or [z3.BoolVal(False)])
    solver = z3.SolverFor("QF_BV")
    solver.add(state_equals(v, encode_state(enc.lay, s)), present)
    assert (solver.check() == z3.sat) == stands, (expiry, "the encoding disagrees")
