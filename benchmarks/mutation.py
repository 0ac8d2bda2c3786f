"""Mutation testing of the core with cosmic-ray (docs/testing.md, "Mutation testing").

    python benchmarks/mutation.py                       # full run: every mutant of every module
    python benchmarks/mutation.py --sample 12 --seed 1  # 12 random mutants per module
    python benchmarks/mutation.py --sample 12 --budget 480 --module model/formula.py

The modules and the fast tests each module's mutants run against are `[tool.cosmic-ray]` in
pyproject.toml.  The sources are copied into a scratch directory, which is put first on the
test command's PYTHONPATH as the package `promisecheck`, and cosmic-ray mutates only that copy:
the checkout is never edited, and the run works for an editable and a plain install alike.
Each module gets a cosmic-ray session (`<scratch>/<module>.sqlite`, readable by `cr-report`).
A mutant is killed when its tests fail or time out; `--json` prints the per-module counts and
the surviving mutants' diffs.
"""
from __future__ import annotations

import argparse
import json
import os
import random
import re
import shutil
import sys
import tempfile
import time
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


@dataclass
class Score:
    """One module's outcome: counts per cosmic-ray test outcome, survivors' diffs, seconds."""
    module: str
    total: int = 0
    killed: int = 0
    survived: int = 0
    incompetent: int = 0
    seconds: float = 0.0
    survivors: list[str] = field(default_factory=list)

    @property
    def score(self) -> float:
        """killed / (killed + survived): mutants that do not even run are not counted."""
        tried = self.killed + self.survived
        return self.killed / tried if tried else 1.0


def load_config(pyproject: Path = ROOT / "pyproject.toml") -> dict:
    """The `[tool.cosmic-ray]` table of pyproject.toml."""
    with pyproject.open("rb") as f:
        return tomllib.load(f)["tool"]["cosmic-ray"]


def mirror(scratch: Path) -> Path:
    """Copy the package folders (pyproject's package-dir) into scratch/promisecheck."""
    with (ROOT / "pyproject.toml").open("rb") as f:
        dirs = tomllib.load(f)["tool"]["setuptools"]["package-dir"]
    pkg = scratch / "promisecheck"
    pkg.mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    for name, folder in dirs.items():
        shutil.copytree(ROOT / folder, pkg / name.split(".")[-1],
                        ignore=shutil.ignore_patterns("__pycache__"))
    return pkg


def test_command(cfg: dict, module: str) -> str:
    """pytest on the module's fast tests (less `cfg["drop"]`), stopping at the first failure,
    with a fixed Hypothesis seed so a mutant's verdict does not depend on the draw.  It runs in
    the scratch directory, so Hypothesis' example database stays out of the checkout."""
    tests = " ".join(t if t.startswith("-") else str(ROOT / t)
                     for t in cfg["tests"][module] if t not in cfg.get("drop", ()))
    return (f"{sys.executable} -m pytest -x -q -p no:cacheprovider --no-header "
            f"--rootdir={ROOT} -o addopts='' -m 'not slow' --hypothesis-seed=0 {tests}")


def init_session(cfg: dict, pkg: Path, module: str, scratch: Path):
    """A cosmic-ray session over the copy of `module`, with its config written beside it."""
    from cosmic_ray.commands import init
    from cosmic_ray.config import serialize_config
    from cosmic_ray.work_db import WorkDB, use_db

    target = pkg / Path(module).parent.name / Path(module).name
    stem = module.replace("/", ".")
    cr = {"module-path": str(target), "timeout": float(cfg["timeout"]),
          "excluded-modules": [], "test-command": test_command(cfg, module),
          "distributor": {"name": "local"}}
    (scratch / f"{stem}.toml").write_text(serialize_config(cr))
    session = scratch / f"{stem}.sqlite"
    with use_db(str(session), WorkDB.Mode.create) as db:
        init(module_paths=[target], work_db=db, operator_cfgs=cfg.get("operators", {}))
    return session, cr


def _place(item) -> tuple:
    """A work item's place in the module, stable across sessions (job ids are random)."""
    m = item.mutations[0]
    return (tuple(m.start_pos), m.operator_name, m.occurrence)


def pick(items: list, sample: int | None, rng: random.Random) -> list:
    """All items, or `sample` of them chosen by rng."""
    if sample is None or sample >= len(items):
        return items
    return rng.sample(items, sample)


def choose(db, cfg: dict, sample: int | None, rng: random.Random) -> list:
    """The work items to run; every other one is recorded as skipped in the session."""
    from cosmic_ray.work_item import WorkerOutcome, WorkResult

    excluded = [re.compile(x) for x in cfg.get("exclude-operators", [])]
    items = list(db.pending_work_items)
    runnable = sorted((w for w in items
                       if not any(x.search(w.mutations[0].operator_name) for x in excluded)),
                      key=_place)
    chosen = pick(runnable, sample, rng)
    skipped = {w.job_id for w in items} - {w.job_id for w in chosen}
    db.set_multiple_results(sorted(skipped), WorkResult(worker_outcome=WorkerOutcome.SKIPPED))
    return chosen


def run_module(cfg: dict, pkg: Path, module: str, scratch: Path, sample: int | None,
               rng: random.Random, deadline: float) -> Score:
    """Mutate and test the chosen work items of one module until the deadline."""
    from cosmic_ray.mutating import mutate_and_test
    from cosmic_ray.work_db import use_db
    from cosmic_ray.work_item import TestOutcome, WorkerOutcome

    session, cr = init_session(cfg, pkg, module, scratch)
    out = Score(module)
    start = time.monotonic()
    with use_db(str(session)) as db:
        for item in choose(db, cfg, sample, rng):
            if time.monotonic() > deadline:
                break
            result = mutate_and_test(item.mutations, cr["test-command"], cr["timeout"])
            db.set_result(item.job_id, result)
            if result.worker_outcome == WorkerOutcome.NO_TEST:
                continue
            out.total += 1
            if result.test_outcome == TestOutcome.KILLED:
                out.killed += 1
            elif result.test_outcome == TestOutcome.SURVIVED:
                out.survived += 1
                out.survivors.append(result.diff or "")
            else:
                out.incompetent += 1
    out.seconds = time.monotonic() - start
    return out


def baseline_passes(cfg: dict, module: str, env: dict) -> bool:
    """The module's fast tests pass on the unmutated copy (else every mutant is 'killed')."""
    import shlex
    import subprocess
    cmd = shlex.split(test_command(cfg, module))
    return subprocess.run(cmd, env=env, capture_output=True).returncode == 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--module", action="append", help="a module of [tool.cosmic-ray] tests")
    ap.add_argument("--sample", type=int, help="random mutants per module (default: all)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--budget", type=float, help="wall-clock seconds for the whole run")
    ap.add_argument("--json", action="store_true", help="print the scores as JSON")
    ap.add_argument("--keep", type=Path, help="keep the sessions in this (new) directory")
    ap.add_argument("--drop", action="append", default=[],
                    help="leave this test file out (to measure the score without it)")
    args = ap.parse_args(argv)
    cfg = {**load_config(), "drop": args.drop}
    modules = args.module or list(cfg["tests"])
    unknown = [m for m in modules if m not in cfg["tests"]]
    if unknown:
        print(f"pyproject.toml: [tool.cosmic-ray.tests] has no entry for {unknown}; expected one "
              f"of {list(cfg['tests'])}", file=sys.stderr)
        return 3
    scores = run_all(cfg, modules, args)
    report(scores, args.json)
    return 0


def run_all(cfg: dict, modules: list[str], args: argparse.Namespace) -> list[Score]:
    """Run every module in one scratch copy, the budget shared out evenly among them."""
    scratch = args.keep or Path(tempfile.mkdtemp(prefix="promisecheck-mutation-"))
    scratch.mkdir(parents=True, exist_ok=args.keep is None)
    pkg = mirror(scratch)
    os.environ["PYTHONPATH"] = os.pathsep.join([str(scratch)] + (
        [os.environ["PYTHONPATH"]] if os.environ.get("PYTHONPATH") else []))
    os.chdir(scratch)
    scores = []
    start = time.monotonic()
    try:
        for i, module in enumerate(modules):
            if not baseline_passes(cfg, module, dict(os.environ)):
                raise SystemExit(f"{module}: its tests fail on the unmutated code: "
                                 f"{test_command(cfg, module)}")
            share = None if args.budget is None else \
                (args.budget - (time.monotonic() - start)) / (len(modules) - i)
            deadline = float("inf") if share is None else time.monotonic() + share
            rng = random.Random(f"{args.seed}:{module}")   # a module's sample ignores the others
            scores.append(run_module(cfg, pkg, module, scratch, args.sample, rng, deadline))
    finally:
        if args.keep is None:
            shutil.rmtree(scratch, ignore_errors=True)
    return scores


def report(scores: list[Score], as_json: bool) -> None:
    if as_json:
        print(json.dumps([{**vars(s), "score": s.score} for s in scores], indent=1))
        return
    for s in scores:
        per = s.seconds / s.total if s.total else 0.0
        print(f"{s.module:<26} killed {s.killed:>4} / {s.killed + s.survived:<4} "
              f"({100 * s.score:5.1f} %)  incompetent {s.incompetent:>3}  "
              f"{s.seconds:7.1f} s  {per:5.1f} s/mutant")
        for d in s.survivors:
            print("    survived:", " | ".join(line for line in d.splitlines()
                                              if line[:1] in "+-" and line[:3] not in ("+++", "---")))


if __name__ == "__main__":
    raise SystemExit(main())
