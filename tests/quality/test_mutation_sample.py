"""The sampled mutation run (docs/testing.md, "Mutation testing"): random cosmic-ray mutants
of each core module against its fast tests, so the score cannot fall unnoticed.

It runs `benchmarks/mutation.py` with a fixed seed and sample size, within a wall-clock
budget, and asserts that no module has more surviving mutants than were measured on this
sample (plus two, as the sample moves when the code does; re-measure with `python
benchmarks/mutation.py --sample 5 --seed 1 --json`), and that the whole run kills most of what
it tried (equivalent mutants count as survivors there, hence a floor of 60 %).  Survivors only
grow with the number tried, so a run cut short by the
budget is judged fairly.  Needs the `mutation` extra (cosmic-ray).
"""
from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SAMPLE, SEED, BUDGET = 5, 1, 480.0
SURVIVORS = {
    "model/executive.py": 1,
    "model/formula.py": 1,
    "model/state.py": 1,
    "model/scenario.py": 0,
    "encodings/transition.py": 0,
    "encodings/layout.py": 2,
    "properties/claims.py": 2,
}
"""Survivors of this sample on the merged code of 16 December 2026 (`python benchmarks/mutation.py
--sample 5 --seed 1 --budget 900 --json`, then scenario.py and executive.py again after the tests
that kill their non-equivalent survivors were added); every one left is judged equivalent in
docs/testing.md."""
SCORE_FLOOR = 0.6
"""killed / tried over all modules; measured: see docs/testing.md."""


@pytest.mark.slow
def test_sampled_mutation_score_is_at_least_the_floor() -> None:
    found = importlib.util.find_spec("cosmic_ray") is not None
    assert found, "cosmic-ray is not installed: pip install '.[test,mutation]' for the slow tier"
    cmd = [sys.executable, str(ROOT / "benchmarks" / "mutation.py"), "--sample", str(SAMPLE),
           "--seed", str(SEED), "--budget", str(BUDGET), "--json"]
    done = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=BUDGET + 300)
    assert done.returncode == 0, (done.returncode, done.stderr[-2000:])
    scores = {s["module"]: s for s in json.loads(done.stdout)}
    assert set(scores) == set(SURVIVORS), (sorted(scores), sorted(SURVIVORS))
    more = {m: (s["survived"], SURVIVORS[m], s["survivors"]) for m, s in scores.items()
            if s["survived"] > SURVIVORS[m] + 2}
    assert not more, more
    killed = sum(s["killed"] for s in scores.values())
    tried = sum(s["killed"] + s["survived"] for s in scores.values())
    assert tried >= len(SURVIVORS), (tried, "the budget left less than one mutant per module")
    assert killed >= SCORE_FLOOR * tried, (killed, tried)
