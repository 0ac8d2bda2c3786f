"""The layout's promises: the pure executive imports no solver, planner, test or plotting
library, and no module imports another module's private names."""
from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = ("model", "encodings", "properties", "proofs", "scenarios", "planning", "cli", "testing")


def test_model_imports_no_heavy_library():
    """Importing every module of promisecheck.model loads none of z3, unified-planning,
    Hypothesis, matplotlib or networkx (a fresh interpreter, so nothing is preloaded)."""
    mods = sorted(p.stem for p in (ROOT / "model").glob("*.py") if p.stem != "__init__")
    code = ("import sys\n" + "".join(f"import promisecheck.model.{m}\n" for m in mods)
            + "bad = [m for m in ('z3', 'unified_planning', 'hypothesis', 'matplotlib', 'networkx')"
              " if m in sys.modules]\nprint(','.join(bad))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "", (mods, out.stdout)


def _private_imports(path: Path, root: Path = ROOT) -> list[str]:
    tree = ast.parse(path.read_text())
    return [f"{path.relative_to(root)}:{node.lineno} {alias.name} from {node.module}"
            for node in ast.walk(tree) if isinstance(node, ast.ImportFrom)
            and (node.module or "").startswith("promisecheck")
            for alias in node.names if alias.name.startswith("_")]


def test_no_private_name_is_imported_across_modules():
    found = [hit for d in SHIPPED for p in sorted((ROOT / d).rglob("*.py"))
             for hit in _private_imports(p)]
    assert found == [], found


def test_a_planted_private_import_is_found(tmp_path):
    """The check above can fail: it sees a private import."""
    (tmp_path / "x.py").write_text("from promisecheck.model.executive import _live\n")
    assert _private_imports(tmp_path / "x.py", tmp_path) == [
        "x.py:1 _live from promisecheck.model.executive"]
