"""The manifest of expected verdicts (tests/verdict_manifest.json), rerun: a change that loses
a proof, or that lets a prover prove a planted bug, fails here."""
from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import pytest

from promisecheck.model.scenario import Scenario, compile_scenario
from promisecheck.proofs.explicit import check_explicit
from promisecheck.proofs.unbounded import prove
from promisecheck.scenarios.catalogue import entry
from promisecheck.scenarios.xenonite import xenonite

MANIFEST = json.loads((Path(__file__).parent / "verdict_manifest.json").read_text())["entries"]


def _scenario(e: dict) -> Scenario:
    """A catalogue entry or "xenonite:RxC", with the entry's Options overrides."""
    name = e["scenario"]
    if name.startswith("xenonite:"):
        r, c = name.split(":")[1].split("x")
        scn = xenonite(robots=int(r), containers=int(c))
    else:
        scn = entry(name).scenario()
    if e.get("options"):
        scn = compile_scenario(replace(scn.spec, options=replace(scn.spec.options, **e["options"])))
    return scn


def _cases(tier: str) -> list:
    marks = [pytest.mark.slow] if tier == "slow" else []
    return [pytest.param(e, marks=marks, id=f"{e['scenario']}-{e['property']}-{e['engine']}")
            for e in MANIFEST if e["tier"] == tier]


@pytest.mark.parametrize("e", _cases("fast") + _cases("slow"))
def test_the_manifest_verdict_still_holds(e):
    if e["engine"] == "bfs-relative":   # the explicit search, times relative to now
        v = check_explicit(_scenario(e), (e["property"],), 100_000, budget=e.get("budget", 240),
                           certify_max_states=20_000, time_base="relative")[0]
        assert v.status == e["expected"], (e, v.describe())
        if v.status == "proved":
            assert "by z3 and yices" in v.reason, v.reason
        return
    v = prove(_scenario(e), (e["property"],), e["engine"], budget=e.get("budget", 240),
              horizon=e.get("horizon", False))[e["property"]]
    assert v.status == e["expected"], (e, v.describe())
    if v.status == "proved":
        assert v.certificate is not None and v.certificate.confirmed, v.certificate


def test_the_manifest_never_expects_a_planted_bug_proved():
    for e in MANIFEST:
        if e["scenario"].startswith("xenonite:") or e.get("options"):
            continue      # the catalogue's expectations are for its own options
        want = entry(e["scenario"]).expected.get(e["property"])
        if e["expected"] == "proved":
            assert want != "violated", e
