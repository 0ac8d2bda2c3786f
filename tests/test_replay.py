"""`promisecheck replay` believes nothing in the file (issue 10): it rebuilds state 0 from the
scenario, replays every step, compares every state and re-derives the violation with the
claims.  Exit codes: 0 the trace holds, 4 trace rejected, 3 malformed input (a one-line error
naming the trace file, never a traceback).  Most tests run `main` in-process for speed."""
from __future__ import annotations

import copy
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any, Callable

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from promisecheck.cli.main import main

OK, REJECTED, BAD_INPUT = 0, 4, 3
REPLAY_EXITS = {OK, BAD_INPUT, REJECTED}
"""Every exit code replay documents (cli/main.py): it has no 'violated' or 'unknown'."""


@pytest.fixture(scope="module")
def trace_doc(tmp_path_factory) -> dict:
    """A real counterexample, as `check --trace` writes it."""
    path = tmp_path_factory.mktemp("trace") / "cx.itf.json"
    code = main(["check", "--engine", "bmc", "bug-take-delayed-resource", "--depth", "12",
                 "--property", "resources_held_exclusively", "--trace", str(path)])
    assert code == 1 and path.exists(), code
    return json.loads(path.read_text())


def _replay(path: Path, capsys) -> tuple[int, str, str]:
    code = main(["replay", str(path)])
    out, err = capsys.readouterr()
    return code, out, err


def _write(tmp_path: Path, doc: Any, name: str = "t.itf.json") -> Path:
    path = tmp_path / name
    path.write_text(json.dumps(doc))
    return path


def _mutated(doc: dict, change: Callable[[dict], None]) -> dict:
    new = copy.deepcopy(doc)
    change(new)
    return new


def test_the_written_trace_replays(trace_doc, tmp_path, capsys) -> None:
    code, out, err = _replay(_write(tmp_path, trace_doc), capsys)
    assert code == OK, (code, err)
    assert "VIOLATED: resources_held_exclusively" in out and "re-derived" in out, out


def test_a_byte_order_mark_is_accepted(trace_doc, tmp_path, capsys) -> None:
    path = tmp_path / "bom.itf.json"
    path.write_bytes(b"\xef\xbb\xbf" + json.dumps(trace_doc).encode())
    assert _replay(path, capsys)[0] == OK


def _set(path: tuple, value: Any) -> Callable[[dict], None]:
    def change(doc: dict) -> None:
        node = doc
        for key in path[:-1]:
            node = node[key]
        node[path[-1]] = value
    return change


def _delete(path: tuple) -> Callable[[dict], None]:
    def change(doc: dict) -> None:
        node = doc
        for key in path[:-1]:
            node = node[key]
        del node[path[-1]]
    return change


MALFORMED = {
    "choice a list": _set(("states", 1, "action_taken", "choice"), ["goal"]),
    "action_taken missing": _delete(("states", 2, "action_taken")),
    "#meta not an object": _set(("#meta",), ["promisecheck"]),
    "scenario_args not an object": _set(("#meta", "scenario_args"), "scenario1"),
    "states a string": _set(("states",), "abc"),
    "states holding an int": _set(("states", 1), 7),
    "duration abc": _set(("states", 1, "action_taken", "choice"), {"duration": "abc"}),
    "robots two": _set(("#meta", "scenario_args", "robots"), "two"),
    "semantics bogus": _set(("#meta", "scenario_args", "semantics"), "bogus"),
    "unknown scenario": _set(("#meta", "scenario_args", "scenario"), "no-such-scenario"),
    "unknown agent": _set(("states", 1, "action_taken", "agent"), "HAL"),
    "violation a number": _set(("#meta", "violation"), 3),
}


def _assert_one_line_error(code: int, err: str, path: Path) -> None:
    assert code == BAD_INPUT, (code, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and str(path) in lines[0], err
    assert "command line" not in err and "Traceback" not in err, err


@pytest.mark.parametrize("case", MALFORMED)
def test_malformed_trace_is_bad_input_naming_the_file(case, trace_doc, tmp_path, capsys) -> None:
    path = _write(tmp_path, _mutated(trace_doc, MALFORMED[case]))
    _assert_one_line_error(*_replay(path, capsys)[::2], path)


APALACHE = {"#meta": {"format": "ITF", "format-description": "https://apalache-mc.org/docs/adr/015adr-trace.html",
                      "description": "Created by Apalache on Sun Dec 13 2026"},
            "vars": ["x"], "states": [{"#meta": {"index": 0}, "x": {"#bigint": "1"}}]}


@pytest.mark.parametrize("content", [json.dumps(APALACHE).encode(), b"\xff\xfe{\"states\": []}",
                                     b"{\"#meta\": {}, \"states\": [", b"[1, 2]"],
                         ids=["apalache", "not-utf8", "truncated-json", "not-an-object"])
def test_unreadable_trace_is_bad_input_naming_the_file(content, tmp_path, capsys) -> None:
    path = tmp_path / "other.itf.json"
    path.write_bytes(content)
    _assert_one_line_error(*_replay(path, capsys)[::2], path)


def test_a_directory_is_bad_input_naming_it(tmp_path, capsys) -> None:
    _assert_one_line_error(*_replay(tmp_path, capsys)[::2], tmp_path)


def _other_violation(doc: dict) -> None:
    doc["#meta"]["violation"] = doc["#meta"]["violation"].replace(
        "resources_held_exclusively", "lifecycle_legal")


REJECTED_CASES = {
    "state 0 edited": _set(("states", 0, "now"), 5),
    "a middle state edited": _set(("states", 3, "ended"), True),
    "empty states": _set(("states",), []),
    "truncated": lambda d: d.update(states=d["states"][:-1]),
    "violation of another property": _other_violation,
    "violation text changed": _set(("#meta", "violation"), "resources_held_exclusively: M9 held twice"),
    "violation not recorded": _set(("#meta", "violation"), None),
    "violation names no property": _set(("#meta", "violation"), "nonsense"),
    "a step that is not enabled": _set(("states", 1, "action_taken"), {"name": "end_scenario"}),
}


@pytest.mark.parametrize("case", REJECTED_CASES)
def test_a_trace_that_does_not_hold_is_rejected(case, trace_doc, tmp_path, capsys) -> None:
    path = _write(tmp_path, _mutated(trace_doc, REJECTED_CASES[case]))
    code, out, err = _replay(path, capsys)
    assert code == REJECTED, (case, code, err)
    assert "trace rejected" in err and str(path) in err and "Traceback" not in err, err
    assert "every state matches" not in out, out


def test_rejected_violation_prints_the_re_derived_one(trace_doc, tmp_path, capsys) -> None:
    path = _write(tmp_path, _mutated(trace_doc, _other_violation))
    code, out, err = _replay(path, capsys)
    assert code == REJECTED and "VIOLATED: resources_held_exclusively" in out, (code, out)
    assert "lifecycle_legal" not in out, out


def test_replay_subprocess_exit_code_and_one_line(trace_doc, tmp_path) -> None:
    path = _write(tmp_path, _mutated(trace_doc, REJECTED_CASES["state 0 edited"]))
    exe = Path(sys.executable).with_name("promisecheck")
    got = subprocess.run([str(exe), "replay", str(path)], capture_output=True, text=True,
                         timeout=120)
    assert got.returncode == REJECTED and "Traceback" not in got.stderr, got.stderr
    assert "state 0" in got.stderr and len(got.stderr.strip().splitlines()) == 1, got.stderr


# ------------------------------------------------------------------------------- fuzz
def _paths(node: Any, here: tuple = ()) -> list[tuple]:
    """Every path to a value inside the document."""
    out = [here]
    if isinstance(node, dict):
        for k, v in node.items():
            out += _paths(v, here + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            out += _paths(v, here + (i,))
    return out


OTHER_VALUES = st.one_of(st.none(), st.booleans(), st.integers(-3, 70000), st.text(max_size=5),
                         st.just([]), st.just({}), st.just([1, "x"]), st.just({"#set": []}))


@st.composite
def mutations(draw, doc: dict) -> tuple[dict, str]:
    """One to three edits: delete a key or item, replace a value by one of another type,
    truncate a list, flip a bool, bump an int, extend a string."""
    new = copy.deepcopy(doc)
    kinds = []
    for _ in range(draw(st.integers(1, 3))):
        paths = [p for p in _paths(new) if p]
        path = draw(st.sampled_from(paths))
        parent = new
        for key in path[:-1]:
            parent = parent[key]
        old, kind = parent[path[-1]], draw(st.sampled_from(["delete", "replace", "tweak", "truncate"]))
        if kind == "delete":
            del parent[path[-1]]
        elif kind == "truncate" and isinstance(old, list):
            parent[path[-1]] = old[:draw(st.integers(0, max(0, len(old) - 1)))]
        elif kind == "tweak" and isinstance(old, bool):
            parent[path[-1]] = not old
        elif kind == "tweak" and isinstance(old, int):
            parent[path[-1]] = old + draw(st.sampled_from([-1, 1, 1000]))
        elif kind == "tweak" and isinstance(old, str):
            parent[path[-1]] = old + draw(st.sampled_from(["x", " ", "1"]))
        else:
            parent[path[-1]] = copy.deepcopy(draw(OTHER_VALUES))   # st.just shares its object
        kinds.append(f"{kind} {path}")
    return new, "; ".join(kinds)


def _contents(doc: Any) -> list | None:
    """The states' contents (what replay compares), or None when `states` is not a list of
    objects."""
    states = doc.get("states") if isinstance(doc, dict) else None
    if not isinstance(states, list) or not all(isinstance(s, dict) for s in states):
        return None
    return [{k: v for k, v in s.items() if k not in ("#meta", "action_taken")} for s in states]


FUZZ_EXAMPLES = 100


def test_fuzz_mutated_traces(trace_doc, capsys) -> None:
    """Mutated traces: replay exits with a documented code, never with a traceback, and never
    accepts a trace whose states were altered, or a truncated one that still records its
    violation."""
    want = _contents(trace_doc)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "fuzz.itf.json"

        @settings(max_examples=FUZZ_EXAMPLES, deadline=None, database=None,
                  suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
        @given(mutations(trace_doc))
        def check(mutation: tuple[dict, str]) -> None:
            doc, what = mutation
            path.write_text(json.dumps(doc))
            code = main(["replay", str(path)])
            out, err = capsys.readouterr()
            assert code in REPLAY_EXITS, (what, code, err[-500:])
            assert "Traceback" not in err, (what, err[-2000:])
            got = _contents(doc)
            if code == OK:
                assert got is not None, what
                assert got == want[:len(got)], ("altered states accepted", what)
                recorded = doc["#meta"].get("violation")
                assert len(got) == len(want) or recorded is None, ("truncated accepted", what)

        start = time.monotonic()
        check()
        print(f"fuzz: {FUZZ_EXAMPLES} mutated traces in {time.monotonic() - start:.1f} s",
              file=sys.stderr)
