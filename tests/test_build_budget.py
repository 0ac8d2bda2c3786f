"""The time budget covers building the encoding, and a long build shows progress."""
from __future__ import annotations

import time

from promisecheck.encodings.transition import Encoding
from promisecheck.proofs.bmc import bmc, build_watch
from promisecheck.scenarios.catalogue import entry
from promisecheck.scenarios.xenonite import xenonite


def test_the_budget_stops_a_long_build_and_says_where():
    scn = xenonite(robots=3, containers=5)   # its transition takes tens of seconds to build
    seen = []
    t0 = time.monotonic()
    got = bmc(scn, ("deadlock_freedom", "promises_kept"), 3, budget=1.0, progress=seen.append)
    spent = time.monotonic() - t0
    for v in got.values():
        assert v.status == "unknown" and v.depth == -1, v
        assert "ran out while building the encoding" in v.reason, v.reason
        assert v.describe().startswith("unknown, no depth checked"), v.describe()
    assert spent < 30, spent    # one guard's build past the deadline, not the whole transition
    assert all(p.building for p in seen), seen


def test_a_build_reports_what_it_builds():
    scn = entry("scenario3").scenario()
    seen = []
    Encoding(scn, on_build=build_watch(None, seen.append, every=0.0)).transition(0)
    kinds = {p.building.split()[0] for p in seen}
    assert {"end_scenario", "formulate_goals", "start_action", "advance_time"} <= kinds, kinds
    assert all(p.depth == -1 and not p.open for p in seen), seen[:3]


def test_the_budget_covers_compiling_the_scenario(capsys):
    """A budget smaller than the scenario's compile time ends every property as unknown,
    saying so, and the long compile is reported: nothing runs outside the budget unannounced."""
    from promisecheck.cli.main import main
    assert main(["check", "--engine", "bmc", "xenonite", "--robots", "3", "--containers", "5", "--depth", "3",
                 "--budget", "0.01"]) == 2
    out = capsys.readouterr()
    assert "compiled xenonite in" in out.err, out.err
    assert out.out.count("ran out while compiling the scenario") == 7, out.out
