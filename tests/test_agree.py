"""The executive and the encoding are the same system.

One-step agreement: from reachable executive states, the labelled successors z3 enumerates
from the transition relation equal the executive's successors (labels and next states), for
every step kind including advance_time.  Trace inclusion: every simulated run is a path of the
encoding.  Hypothesis drives the random walks that pick the states.
"""
from __future__ import annotations

import z3
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from promisecheck.encodings.layout import decode_state, encode_state, state_equals
from promisecheck.encodings.transition import Encoding
from promisecheck.model.executive import successors
from promisecheck.model.simulate import simulate
from promisecheck.scenarios.catalogue import CATALOGUE, entry
from promisecheck.testing.agree import z3_successors

SMALL = [e.name for e in CATALOGUE]
LATE = ("scenario3", "scenario4", "mutual-rejection", "promise-late",
        "bug-no-timeout-promiser-fails", "bug-timeout-shorter-than-promise")
"""Entries checked again with Options.latency > 0 (answers, plans, replication late)."""
_ENC: dict[tuple[str, int], Encoding] = {}


def _enc(name: str, latency: int = 0) -> Encoding:
    if (name, latency) not in _ENC:
        scn = entry(name).scenario()
        _ENC[name, latency] = Encoding(scn.with_options(latency=latency) if latency else scn)
    return _ENC[name, latency]


def _walk(enc: Encoding, seed: int, length: int):
    run = simulate(enc.scn, seed, max_steps=length, scheduler="random")
    return run


def test_encode_decode_roundtrip_on_simulated_states() -> None:
    enc = _enc("scenario3")
    run = _walk(enc, 1, 60)
    for s in run.states:
        assert decode_state(enc.lay, encode_state(enc.lay, s)) == s


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(name=st.sampled_from(SMALL), seed=st.integers(0, 10_000), length=st.integers(0, 40))
def test_one_step_agreement(name: str, seed: int, length: int) -> None:
    enc = _enc(name)
    s = _walk(enc, seed, length).final
    got = z3_successors(enc, s)
    want = set(successors(enc.scn, s))
    assert got == want, (name, s.now, sorted(x.name for x, _ in got ^ want))


def _is_path(enc, run) -> bool:
    """The simulated run, step for step and state for state, is a path of the encoding."""
    solver = z3.Solver()
    solver.add(enc.init(enc.sv(0)))
    for i, (step, s2) in enumerate(zip(run.steps, run.states[1:])):
        solver.add(enc.transition(i), enc.step_equals(i, step),
                   state_equals(enc.sv(i + 1), encode_state(enc.lay, s2)))
    return solver.check() == z3.sat


@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(name=st.sampled_from(SMALL), seed=st.integers(0, 10_000))
def test_simulated_runs_are_paths_of_the_encoding(name: str, seed: int) -> None:
    enc = _enc(name)
    run = _walk(enc, seed, 40)
    assert _is_path(enc, run), (name, seed, len(run.steps))


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(name=st.sampled_from(LATE), latency=st.sampled_from([1, 2]),
       seed=st.integers(0, 10_000), length=st.integers(0, 40))
def test_one_step_agreement_with_latency(name: str, latency: int, seed: int, length: int) -> None:
    enc = _enc(name, latency)
    s = _walk(enc, seed, length).final
    got = z3_successors(enc, s)
    want = set(successors(enc.scn, s))
    assert got == want, (name, latency, s.now, sorted(x.label() for x, _ in got ^ want))


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(name=st.sampled_from(LATE), latency=st.sampled_from([1, 2]), seed=st.integers(0, 10_000))
def test_simulated_runs_are_paths_of_the_encoding_with_latency(name: str, latency: int,
                                                               seed: int) -> None:
    enc = _enc(name, latency)
    run = _walk(enc, seed, 40)
    assert _is_path(enc, run), (name, latency, seed, len(run.steps))


def test_xenonite_small_states_agree() -> None:
    """Xenonite itself (2 robots, 1 container): sampled states of one run."""
    from promisecheck.scenarios.xenonite import xenonite
    enc = Encoding(xenonite(robots=2, containers=1))
    run = simulate(enc.scn, 3, max_steps=120)
    for s in run.states[::20]:
        assert z3_successors(enc, s) == set(successors(enc.scn, s)), s.now
