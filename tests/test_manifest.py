"""The manifest of expected verdicts (tests/verdict_manifest.json), rerun: a change that loses
a proof, or that lets a prover prove a planted bug, fails here."""
from __future__ import annotations

import json
from pathlib import Path

import pytest

from promisecheck.proofs.unbounded import prove
from promisecheck.scenarios.catalogue import entry

MANIFEST = json.loads((Path(__file__).parent / "verdict_manifest.json").read_text())["entries"]


def _cases(tier: str) -> list:
    marks = [pytest.mark.slow] if tier == "slow" else []
    return [pytest.param(e, marks=marks, id=f"{e['scenario']}-{e['property']}-{e['engine']}")
            for e in MANIFEST if e["tier"] == tier]


@pytest.mark.parametrize("e", _cases("fast") + _cases("slow"))
def test_the_manifest_verdict_still_holds(e):
    v = prove(entry(e["scenario"]).scenario(), (e["property"],), e["engine"], budget=240)[e["property"]]
    assert v.status == e["expected"], (e, v.describe())
    if v.status == "proved":
        assert v.certificate is not None and v.certificate.confirmed, v.certificate


def test_the_manifest_never_expects_a_planted_bug_proved():
    for e in MANIFEST:
        want = entry(e["scenario"]).expected.get(e["property"])
        if e["expected"] == "proved":
            assert want != "violated", e
