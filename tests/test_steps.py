"""The one table of steps (model/steps.py) and the typed state variables of the encoding:
every layer has a guard and an effect for every row, effects write only state variables, and
what the executive changes in a step lies inside the encoding's write set of that step."""
from __future__ import annotations

import pytest
import z3

from promisecheck.encodings.layout import MONITOR_PREFIX, EncodingError, Writes, encode_state
from promisecheck.encodings.transition import Encoding
from promisecheck.model import executive
from promisecheck.model.simulate import simulate
from promisecheck.model.steps import STEP_NAMES, STEPS, StepKind
from promisecheck.scenarios.catalogue import entry


def missing_in_layers(rows: tuple[StepKind, ...]) -> list[str]:
    """Every (layer, function) a row lacks: the executive's GUARDS/EFFECTS entries and the
    encoding's guard_<name>/effect_<name> methods."""
    out = []
    for k in rows:
        out += [f"executive.GUARDS[{k.name}]"] * (k.name not in executive.GUARDS)
        out += [f"executive.EFFECTS[{k.name}]"] * (k.name not in executive.EFFECTS)
        out += [f"Encoding.{p}_{k.name}" for p in ("guard", "effect")
                if not callable(getattr(Encoding, f"{p}_{k.name}", None))]
    return out


def test_every_row_has_a_guard_and_an_effect_in_every_layer():
    assert missing_in_layers(STEPS) == [], missing_in_layers(STEPS)
    assert set(executive.GUARDS) == set(executive.EFFECTS) == set(STEP_NAMES), (
        set(executive.GUARDS) ^ set(STEP_NAMES))


def test_a_row_without_its_functions_is_reported():
    row = StepKind("teleport_agent", "agent", None, True, "planted: no layer implements it")
    assert missing_in_layers((row,)) == [
        "executive.GUARDS[teleport_agent]", "executive.EFFECTS[teleport_agent]",
        "Encoding.guard_teleport_agent", "Encoding.effect_teleport_agent"]


def test_names_are_unique_and_globals_come_first_and_last():
    assert len(set(STEP_NAMES)) == len(STEP_NAMES), STEP_NAMES
    assert STEP_NAMES[0] == "end_scenario" and STEP_NAMES[-1] == "advance_time", STEP_NAMES


def test_writing_a_non_variable_is_an_error():
    enc = Encoding(entry("scenario3").scenario())
    u = Writes(enc.sv(0))
    with pytest.raises(EncodingError, match="not a variable of state 0"):
        u[z3.Bool("gmod0@0")] = True            # a misspelt variable
    with pytest.raises(EncodingError, match="not a variable of state 0"):
        u[enc.sv(1).now] = 3                    # the next state's variable
    with pytest.raises(EncodingError, match="does not fit"):
        u[enc.sv(0).gmode[0]] = 1 << enc.w.mode  # a code wider than its variable
    u[enc.sv(0).gmode[0]] = 5
    assert u.names() == {"gmode0"}, u.names()


@pytest.mark.parametrize("name", ["scenario3", "scenario4", "bug-no-timeout-promiser-fails"])
def test_the_executive_changes_only_the_encodings_write_set(name):
    """Support check: along simulated runs, every encoded variable the executive's step
    changes is in the encoding's write set for that step kind."""
    scn = entry(name).scenario()
    enc = Encoding(scn)
    writes = {k: enc.writes_of(k) for k in STEP_NAMES}
    seen = set()
    for seed in range(4):
        run = simulate(scn, seed, scheduler="random", time_bound=120)
        for s, st, s2 in zip(run.states, run.steps, run.states[1:]):
            before, after = encode_state(enc.lay, s), encode_state(enc.lay, s2)
            changed = {n for n in before if before[n] != after[n]
                       and not n.startswith(MONITOR_PREFIX)}   # history: set after every step
            assert changed <= writes[st.name], (name, st, changed - writes[st.name])
            seen.add(st.name)
    assert len(seen) >= 8, seen


def test_the_support_check_sees_a_write_outside_the_set():
    """The check above can fail: advance_time's write set does not hold a goal's mode."""
    enc = Encoding(entry("scenario3").scenario())
    assert "gmode0" not in enc.writes_of("advance_time")
    assert "gmode0" in enc.writes_of("dispatch_goal")
