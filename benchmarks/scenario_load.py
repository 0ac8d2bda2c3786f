"""Load time of Xenonite 3 × 5: the shipped file (scenarios/files/xenonite.cx, through the
loader) against the Python definition it replaced (tests/reference/xenonite_py.py, removed after
commit 4af1a7c; read back from git history, so this needs a clone with that commit), side by side
in one run, interleaved, medians of 5.  Both the spec alone and spec + compile_scenario
(which is shared, and dominates).

    .venv/bin/python benchmarks/scenario_load.py
"""
from __future__ import annotations

import importlib.util
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from promisecheck.model.scenario import compile_scenario
from promisecheck.scenarios.xenonite import xenonite_spec

ROOT = Path(__file__).resolve().parents[1]


FROZEN = "4af1a7c:tests/reference/xenonite_py.py"


def python_definition():
    try:
        text = subprocess.run(["git", "show", FROZEN], cwd=ROOT, check=True, capture_output=True,
                              text=True).stdout
    except (OSError, subprocess.CalledProcessError) as e:
        sys.exit(f"scenario_load: cannot read {FROZEN} from git ({e}); this benchmark needs a clone "
                 "with the project's history")
    path = Path(tempfile.mkdtemp()) / "xenonite_py.py"
    path.write_text(text)
    spec = importlib.util.spec_from_file_location("reference_xenonite_py", path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    return mod.xenonite_spec


def seconds(fn) -> float:
    t = time.perf_counter()
    fn()
    return time.perf_counter() - t


def main(runs: int = 5) -> None:
    old = python_definition()
    cases = {"python spec": lambda: old("apr2022", 3, 5),
             "file spec": lambda: xenonite_spec("apr2022", 3, 5),
             "python spec + compile": lambda: compile_scenario(old("apr2022", 3, 5)),
             "file spec + compile": lambda: compile_scenario(xenonite_spec("apr2022", 3, 5))}
    times: dict[str, list[float]] = {k: [] for k in cases}
    for _ in range(runs):
        for k, fn in cases.items():
            times[k].append(seconds(fn))
    med = {k: statistics.median(v) for k, v in times.items()}
    for k, m in med.items():
        print(f"{k:<24} median {m * 1000:9.2f} ms  over {runs} runs")
    print(f"ratio file/python, spec only:      {med['file spec'] / med['python spec']:.1f}")
    print(f"ratio file/python, with compile:   "
          f"{med['file spec + compile'] / med['python spec + compile']:.3f}")


if __name__ == "__main__":
    main()
