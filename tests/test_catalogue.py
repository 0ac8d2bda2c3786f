"""Every catalogue scenario through BMC: each property's verdict is the expected one, and
every counterexample replays on the executive and is confirmed by the concrete check."""
from __future__ import annotations

import pytest

from promisecheck.proofs.bmc import bmc
from promisecheck.proofs.trace import replay
from promisecheck.proofs.verdict import HOLDS_TO_DEPTH, VIOLATED
from promisecheck.properties.claims import PROPERTIES, check_run
from promisecheck.scenarios.catalogue import CATALOGUE, Entry


def _params():
    for e in CATALOGUE:
        marks = [pytest.mark.slow] if e.slow else []
        yield pytest.param(e, id=e.name, marks=marks)


@pytest.mark.parametrize("e", list(_params()))
def test_catalogue_verdicts(e: Entry) -> None:
    scn = e.scenario()
    verdicts = bmc(scn, PROPERTIES, e.depth)
    got = {p: "violated" if v.status == VIOLATED else "holds" if v.status == HOLDS_TO_DEPTH else v.status
           for p, v in verdicts.items()}
    assert got == e.expected, (got, e.expected)
    for p, v in verdicts.items():
        if v.status != VIOLATED:
            continue
        rep = replay(scn, v.trace.steps)
        assert rep.mismatch is None, (p, rep.mismatch)
        assert rep.states == v.trace.states, p
        found = check_run(scn, rep.states, rep.steps, (p,))[p]
        assert found is not None, (p, "the concrete check does not see the violation")


def test_every_property_has_a_planted_bug_that_is_caught() -> None:
    planted = {e.planted for e in CATALOGUE if e.planted}
    assert planted == set(PROPERTIES), (planted, PROPERTIES)
    for e in CATALOGUE:
        if e.planted:
            assert e.expected[e.planted] == "violated", e.name
