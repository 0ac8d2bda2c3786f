"""Load time of Xenonite 3 × 5: the shipped file (scenarios/files/xenonite.cx, through the
loader) against the Python definition it replaced (tests/reference/xenonite_py.py, removed after
commit 4af1a7c; read back from git history, so this needs a clone with that commit), side by side
in one run, interleaved, medians of 5.  Both the spec alone and spec + compile_scenario
(which is shared, and dominates).  Then the cost of the second reading by unified-planning
(scenarios/up_check.py): in this process without the check, with it (its cache cleared
before each load), and with it cached; and a whole fresh process loading the file, with and
without the check (unified-planning's import included), medians of 5 each.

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
from promisecheck.scenarios.loader import load
from promisecheck.scenarios.up_check import up_read
from promisecheck.scenarios.xenonite import xenonite_file, xenonite_spec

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


PARAMS = {"configuration": "apr2022", "robots": 3, "containers": 5}


def fresh_process(up_check: bool) -> float:
    """Seconds for a new interpreter to import the loader and load Xenonite 3 × 5."""
    code = ("from promisecheck.scenarios.loader import load\n"
            f"load({xenonite_file()!r}, {PARAMS!r}, up_check={up_check})")
    t = time.perf_counter()
    subprocess.run([sys.executable, "-c", code], check=True)
    return time.perf_counter() - t


def cross_check_cost(runs: int = 5) -> None:
    def uncached() -> None:
        up_read.cache_clear()
        load(xenonite_file(), PARAMS)
    cases = {"file spec, no cross-check": lambda: load(xenonite_file(), PARAMS, up_check=False),
             "file spec, cross-check": uncached,
             "file spec, cross-check cached": lambda: load(xenonite_file(), PARAMS)}
    procs = {"process, no cross-check": lambda: fresh_process(False),
             "process, cross-check": lambda: fresh_process(True)}
    times: dict[str, list[float]] = {k: [] for k in (*cases, *procs)}
    for _ in range(runs):
        for k, fn in cases.items():
            times[k].append(seconds(fn))
        for k, fn in procs.items():
            times[k].append(fn())
    med = {k: statistics.median(v) for k, v in times.items()}
    for k, m in med.items():
        print(f"{k:<30} median {m * 1000:9.2f} ms  over {runs} runs")
    base = med["file spec, no cross-check"]
    print(f"ratio with/without cross-check, in process:       {med['file spec, cross-check'] / base:.1f}")
    print(f"ratio with/without cross-check, cached:           "
          f"{med['file spec, cross-check cached'] / base:.2f}")
    print(f"ratio with/without cross-check, fresh process:    "
          f"{med['process, cross-check'] / med['process, no cross-check']:.2f}")


if __name__ == "__main__":
    main()
    cross_check_cost()
