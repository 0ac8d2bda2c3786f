"""The sampled mutation run (docs/testing.md, "Mutation testing"): random cosmic-ray mutants
of each core module against its fast tests, so the score cannot fall unnoticed.

It runs `benchmarks/mutation.py` with a fixed seed and sample size, within a wall-clock
budget, and asserts every module's score (killed / killed + survived) is at least the floor
measured when the floor was set.  Needs the `mutation` extra (cosmic-ray).
"""
from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SAMPLE, SEED, BUDGET = 10, 1, 540.0
FLOORS = {
    "model/executive.py": 0.8,
    "model/formula.py": 0.8,
    "model/state.py": 0.8,
    "model/scenario.py": 0.8,
    "encodings/transition.py": 0.8,
    "encodings/layout.py": 0.8,
    "properties/claims.py": 0.8,
}
"""Per module, the lowest score this sample may have (measured: docs/testing.md)."""


@pytest.mark.slow
def test_sampled_mutation_score_is_at_least_the_floor() -> None:
    found = importlib.util.find_spec("cosmic_ray") is not None
    assert found, "cosmic-ray is not installed: pip install '.[test,mutation]' for the slow tier"
    cmd = [sys.executable, str(ROOT / "benchmarks" / "mutation.py"), "--sample", str(SAMPLE),
           "--seed", str(SEED), "--budget", str(BUDGET), "--json"]
    done = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=BUDGET + 300)
    assert done.returncode == 0, (done.returncode, done.stderr[-2000:])
    scores = {s["module"]: s for s in json.loads(done.stdout)}
    assert set(scores) == set(FLOORS), (sorted(scores), sorted(FLOORS))
    low = {m: (s["killed"], s["killed"] + s["survived"], s["survivors"])
           for m, s in scores.items() if s["score"] < FLOORS[m]}
    assert not low, low
    tried = sum(s["killed"] + s["survived"] for s in scores.values())
    assert tried >= len(FLOORS) * SAMPLE // 2, (tried, "the budget cut the sample in half")
