"""Bounded representations are checked, never wrapped: the encoding's widths are derived from
the scenario's constants and the depth, a state past the horizon is refused, and near and
beyond each power of two the symbolic engine gives the verdicts of the explicit one."""
from __future__ import annotations

from dataclasses import replace

import pytest

from promisecheck.encodings.layout import (
    Layout,
    Unsupported,
    encode_state,
    horizon_for_depth,
    max_jump,
    widths_for,
)
from promisecheck.encodings.transition import Encoding
from promisecheck.model.executive import initial_state
from promisecheck.model.scenario import Scenario, compile_scenario
from promisecheck.proofs.bmc import bmc
from promisecheck.proofs.explicit import check_explicit
from promisecheck.scenarios.catalogue import entry


def _with(name: str, **options: object) -> Scenario:
    spec = entry(name).scenario().spec
    return compile_scenario(replace(spec, options=replace(spec.options, **options)))


def test_times_hold_the_horizon_plus_every_constant():
    """none_time lies above the latest now, the largest constant and one more jump."""
    scn = _with("scenario4", pending_timeout=65535)
    w = widths_for(scn, horizon_for_depth(scn, 12))
    assert max_jump(scn) == 65535, max_jump(scn)
    assert w.max_now == 12 * 65535, w.max_now
    assert w.none_time > w.max_now + 2 * 65535, (w.time, w.none_time)
    assert w.time == (w.max_now + 2 * 65535 + 2).bit_length(), w.time


def test_a_state_past_the_horizon_is_refused():
    scn = entry("scenario3").scenario()
    lay = Layout(scn, max_now=10)
    s = replace(initial_state(scn), now=11)
    with pytest.raises(Unsupported, match="past the encoding's horizon 10"):
        encode_state(lay, s)
    assert encode_state(lay, replace(s, now=10))["now"] == 10


def test_negative_promise_offsets_are_refused_not_wrapped():
    spec = entry("scenario3").scenario().spec
    cls = [replace(g, promises=tuple(replace(p, offset=-3) for p in g.promises))
           for g in spec.goal_classes]
    scn = compile_scenario(replace(spec, goal_classes=tuple(cls)))
    with pytest.raises(Unsupported, match="offsets below 0"):
        Encoding(scn)


def test_the_16_bit_wrap_is_gone():
    """The wrong verdict of the issue: with a pending timeout of 65535, BMC said "no
    counterexample up to depth 12" on scenario4's promises_kept while BFS found one (atomic
    locks, as when the issue was found: per-mutex answers need more steps to get there)."""
    scn = _with("scenario4", pending_timeout=65535, locks="atomic")
    got = bmc(scn, ("promises_kept",), 12)["promises_kept"]
    want = check_explicit(scn, ("promises_kept",), 12)[0]
    assert (got.status, got.depth) == (want.status, want.depth) == ("violated", 12), (got, want)


@pytest.mark.parametrize("timeout", [0, 1, 2, 255, 256, 32767, 65534, 65535, 65536, 1 << 20])
def test_bmc_agrees_with_bfs_near_each_power_of_two(timeout):
    """Every property, depth 9, pending timeouts around the old 16-bit limit and beyond."""
    scn = _with("bug-timeout-shorter-than-promise", pending_timeout=timeout)
    props = ("deadlock_freedom", "timeout_soundness", "promises_kept")
    got = bmc(scn, props, 9)
    want = {v.property: v for v in check_explicit(scn, props, 9)}
    for p in props:
        assert _outcome(got[p]) == _outcome(want[p]), (timeout, p, got[p], want[p])


def _outcome(v) -> tuple[str, int]:
    """Violated at a depth, or not violated to a depth (bfs may also have proved it)."""
    return ("violated" if v.status == "violated" else "not violated", v.depth)
