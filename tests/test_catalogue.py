"""Every catalogue scenario through BMC: each property's verdict is the expected one, and
every counterexample replays on the executive and is confirmed by the concrete check.  The
liveness verdicts an entry states are decided on its whole abstract graph (proofs/lasso.py),
and every lasso replays, closes and, written as ITF, is accepted by `promisecheck replay`."""
from __future__ import annotations

import pytest

from promisecheck.cli.main import main
from promisecheck.proofs.bmc import bmc
from promisecheck.proofs.lasso import check_liveness, lasso_violation
from promisecheck.proofs.trace import replay, to_itf, write_itf
from promisecheck.proofs.verdict import HOLDS_TO_DEPTH, VIOLATED
from promisecheck.properties.claims import PROPERTIES, check_run
from promisecheck.properties.liveness import LIVENESS_PROPERTIES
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
    """Every safety property has a planted entry; a planted liveness bug (waits_end of
    xenonite-start-machine-waits) is expected violated too, and its verdict is checked by
    test_catalogue_liveness_verdicts."""
    planted = {e.planted for e in CATALOGUE if e.planted}
    assert planted & set(PROPERTIES) == set(PROPERTIES), (planted, PROPERTIES)
    assert planted <= set(PROPERTIES) | set(LIVENESS_PROPERTIES), planted
    for e in CATALOGUE:
        if e.planted:
            assert {**e.expected, **e.liveness}[e.planted] == "violated", e.name


def _liveness_params():
    for e in CATALOGUE:
        if e.liveness:
            marks = [pytest.mark.slow] if e.slow else []   # xenonite-start-machine-waits: 13k
            yield pytest.param(e, id=e.name, marks=marks)  # abstract states, 50 s of CPU


@pytest.mark.parametrize("e", list(_liveness_params()))
def test_catalogue_liveness_verdicts(e: Entry, tmp_path) -> None:
    """The stated liveness verdicts, on the whole abstract graph: "holds" only when every
    reachable abstract state was explored; "violated" with a lasso that replays on the
    executive, closes, violates the property by the replay check, and is accepted by
    `promisecheck replay` as ITF with `loop`."""
    scn = e.scenario()
    verdicts = check_liveness(scn, tuple(e.liveness), max_states=200_000)
    got = {p: "violated" if v.status == VIOLATED else "holds" if v.status == HOLDS_TO_DEPTH
           else v.status for p, v in verdicts.items()}
    assert got == e.liveness, ({p: v.describe() for p, v in verdicts.items()}, e.liveness)
    for p, v in verdicts.items():
        if v.status != VIOLATED:
            assert "reachable abstract states explored" in v.reason, (p, v.reason)
            continue
        c = v.trace
        rep = replay(scn, c.steps)
        assert rep.mismatch is None and rep.states == c.states, (p, rep.mismatch)
        msg, why = lasso_violation(scn, p, c.states, c.steps, c.loop)
        assert msg is not None, (p, why)
        path = write_itf(tmp_path / f"{p}.itf.json",
                         to_itf(scn, c.states, c.steps, f"{p}: {v.reason}", {"scenario": e.name},
                                c.loop))
        assert main(["replay", str(path)]) == 0, p
