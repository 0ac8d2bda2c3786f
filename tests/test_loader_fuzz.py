"""Fuzzing the scenario loader with mutations of the shipped files.

Each example copies the shipped files into a fresh folder, mutates one of them (a deleted
s-expression — a deleted key —, an atom replaced by a token of the wrong type, a deleted or
inserted parenthesis — a broken formula —, truncation, non-UTF-8 bytes) and loads it as the
command line does (`load`, then `compile_scenario` for the small scenarios; Xenonite's compile
takes seconds and its loader is where its names are checked).  The outcome must be a scenario
or the toolkit's own InputError: one line, naming FILE:LINE:COL — never another exception.
"""
from __future__ import annotations

import shutil
from importlib import resources
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from promisecheck.model.errors import InputError
from promisecheck.model.scenario import compile_scenario
from promisecheck.scenarios.loader import load
from promisecheck.scenarios.sexpr import read_text

FILES = resources.files("promisecheck.scenarios") / "files"
# (file to mutate, scenario file to load, compile it too?)
TARGETS = [("catalogue/scenario3.cx", "catalogue/scenario3.cx", True),
           ("running-example.cx", "catalogue/scenario4.cx", True),
           ("running-example.pddl", "catalogue/scenario3.cx", True),
           ("starter.cx", "starter.cx", True),
           ("starter-domain.pddl", "starter.cx", True),
           ("xenonite.cx", "xenonite.cx", False),
           ("xenonite-apr2022.pddl", "xenonite.cx", False)]
TOKENS = ["(", ")", "()", "-1", "2.5", "foo", "?zz", '"x"', "(and)", "(not)", "$nope", "@nope",
          "(for)", "(by)", "- object", ";", "\t", "(= a)", "999999999999", "yes"]


def _spans(text: str) -> list[tuple[int, int]]:
    """(start, end) of every s-expression of the text (lists and atoms)."""
    out = []
    lines = text.split("\n")
    offsets = [0]
    for line in lines:
        offsets.append(offsets[-1] + len(line) + 1)

    def walk(n, end_hint=None):
        start = offsets[n.line - 1] + n.column - 1
        if n.items is None:
            out.append((start, start + len(n.text) + (2 if n.quoted else 0)))
            return
        for c in n.items:
            walk(c)
        depth, i = 0, start
        while i < len(text):
            if text[i] == "(":
                depth += 1
            elif text[i] == ")":
                depth -= 1
                if depth == 0:
                    break
            elif text[i] == '"':
                i = text.index('"', i + 1)
            elif text[i] == ";":
                i = text.index("\n", i)
                continue
            i += 1
        out.append((start, i + 1))
    for n in read_text(text, "x"):
        walk(n)
    return out


@st.composite
def mutants(draw):
    target, scenario, compile_too = draw(st.sampled_from(TARGETS))
    raw = (FILES / target).read_bytes()
    text = raw.decode("utf-8")
    kind = draw(st.sampled_from(["delete", "replace", "paren", "truncate", "bytes", "dup"]))
    if kind in ("delete", "replace", "dup"):
        a, b = draw(st.sampled_from(_spans(text)))
        new = {"delete": "", "dup": text[a:b] + " " + text[a:b],
               "replace": draw(st.sampled_from(TOKENS))}[kind]
        raw = (text[:a] + new + text[b:]).encode("utf-8")
    elif kind == "paren":
        where = [i for i, ch in enumerate(text) if ch in "()"]
        i = draw(st.sampled_from(where))
        raw = (text[:i] + draw(st.sampled_from(["", "((", "))"])) + text[i + 1:]).encode()
    elif kind == "truncate":
        raw = raw[:draw(st.integers(0, len(raw) - 1))]
    else:
        i = draw(st.integers(0, len(raw)))
        raw = raw[:i] + draw(st.binary(min_size=1, max_size=4)) + raw[i:]
    return target, scenario, compile_too, kind, raw


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                  HealthCheck.data_too_large])
@given(mutants())
def test_a_mutated_file_loads_or_gives_one_located_line(tmp_path_factory, m):
    target, scenario, compile_too, kind, raw = m
    root = tmp_path_factory.mktemp("files")
    shutil.copytree(str(FILES), root, dirs_exist_ok=True)
    (root / target).write_bytes(raw)
    assert_loads_or_located(root, target, scenario, compile_too, kind)


def assert_loads_or_located(root: Path, target: str, scenario: str, compile_too: bool,
                            kind: str) -> None:
    """The property: a scenario, or one located line; any other exception propagates."""
    try:
        spec = load(str(root / scenario)).spec
        if compile_too:
            compile_scenario(spec)
    except InputError as exc:
        msg = str(exc)
        assert "\n" not in msg, (kind, target, msg)
        assert exc.line is not None and exc.column is not None, (kind, target, msg)
        assert Path(exc.source).name in {Path(target).name, Path(scenario).name,
                                         "running-example.cx", "running-example.pddl",
                                         "starter-domain.pddl", "xenonite-apr2022.pddl"}, msg


def test_a_planted_crash_is_not_swallowed(tmp_path, monkeypatch):
    """The property can fail: a loader that crashes with a KeyError is reported, as is an
    InputError without a position."""
    import promisecheck.scenarios.loader as loader
    shutil.copytree(str(FILES), tmp_path, dirs_exist_ok=True)

    def crash(*args, **kwargs):
        raise KeyError("planted")
    monkeypatch.setattr(loader, "whole", crash)
    with pytest.raises(KeyError):
        assert_loads_or_located(tmp_path, "starter.cx", "starter.cx", True, "none")

    def unlocated(*args, **kwargs):
        raise InputError("planted", source="starter.cx")
    monkeypatch.setattr(loader, "whole", unlocated)
    with pytest.raises(AssertionError):
        assert_loads_or_located(tmp_path, "starter.cx", "starter.cx", True, "none")
