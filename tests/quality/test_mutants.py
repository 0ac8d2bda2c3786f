"""The quality tier (issue 4): every mutant in MUTANTS — one small deliberate bug in the
executive, the encoding or the From/Until code, patched in for the test only — is caught by
its cross-check, and the same cross-check passes on the same input with the shipped code.

`python -m pytest -q tests/quality` ends with a table of which cross-check caught which
mutant and on what (conftest.py prints it).
"""
from __future__ import annotations

import pkgutil
import types

import pytest

from . import crosschecks
from .mutants import MUTANTS, Mutant, applied, detects, passes_without

FORMULA_MUTANTS = [m for m in MUTANTS if m.check == "formula_agreement"]


def _resolve(m: Mutant) -> object:
    """The patched thing as the shipped code looks it up."""
    target = pkgutil.resolve_name(m.target)
    return target if m.item is None else target[m.item]


def _module_of(target: str) -> str:
    """The module a dotted target lives in (the longest prefix that is a module)."""
    parts = target.split(".")
    for n in range(len(parts) - 1, 0, -1):
        obj = pkgutil.resolve_name(".".join(parts[:n]))
        if isinstance(obj, types.ModuleType):
            return obj.__name__
    raise ValueError(target)


@pytest.mark.parametrize("m", MUTANTS, ids=lambda m: m.name)
def test_mutant_is_caught(m: Mutant, record_property) -> None:
    ev = detects(m)
    assert ev is not None, (m.name, m.check, m.space, "the cross-check misses the mutant")
    clean = passes_without(ev)
    assert clean is None, (m.name, ev.input, "fails without the mutant too", clean)
    for key, value in (("mutant", m.name), ("patches", m.patches), ("caught_by", ev.check),
                       ("input", repr(ev.input)), ("evidence", ev.detail)):
        record_property(key, value)


@pytest.mark.parametrize("m", MUTANTS, ids=lambda m: m.name)
def test_mutant_patches_and_restores_its_target(m: Mutant) -> None:
    shipped = _resolve(m)
    assert shipped is not m.new, m.name
    with applied(m):
        got = _resolve(m)
        assert got is m.new, (m.name, got)
    got = _resolve(m)
    assert got is shipped, (m.name, got, shipped)


def test_mutant_table_spans_the_layers_and_the_checks() -> None:
    names = [m.name for m in MUTANTS]
    assert len(names) == len(set(names)) >= 10, names
    layers = {_module_of(m.target) for m in MUTANTS}
    want = {"promisecheck.model.executive", "promisecheck.encodings.transition",
            "promisecheck.model.formula", "promisecheck.encodings.formula_z3"}
    assert want <= layers, (want - layers, layers)
    used = {m.check for m in MUTANTS}
    assert used == set(crosschecks.CHECKS), (used, set(crosschecks.CHECKS))


def _spaces() -> list:
    """Each distinct (cross-check, search space) of the table once."""
    seen = {(m.check, m.space): None for m in MUTANTS}
    return [pytest.param(c, s, id=f"{c}-{s[0] if isinstance(s, tuple) else s}") for c, s in seen]


@pytest.mark.slow
@pytest.mark.parametrize("check,space", _spaces())
def test_cross_checks_pass_on_the_shipped_code(check: str, space) -> None:
    """Without mutants every search space is clean, not only the input a mutant failed on."""
    found = crosschecks.CHECKS[check].search(crosschecks.Context(), space)
    assert found is None, (check, found)


@pytest.mark.slow
@pytest.mark.parametrize("m", FORMULA_MUTANTS, ids=lambda m: m.name)
def test_hypothesis_alone_finds_formula_mutants(m: Mutant) -> None:
    """Without the worked examples, Hypothesis still finds (and shrinks) a disagreement."""
    with applied(m):
        found = crosschecks.formula_hypothesis_search(crosschecks.Context(), m.space)
    assert found is not None, m.name
    clean = crosschecks.formula_run(crosschecks.Context(), found[0])
    assert clean is None, (m.name, found, clean)


def test_a_stale_source_edit_is_refused() -> None:
    """An edit whose snippet is gone from the shipped function raises instead of testing old
    code; a present snippet compiles."""
    from promisecheck.model.state import Mode

    from .mutants import EX, StaleMutant, edited
    with pytest.raises(StaleMutant, match="occurs 0 times"):
        edited(f"{EX}.is_promising", "return g.mode == Mode.NOWHERE", "return True")()
    fn = edited(f"{EX}.is_promising", "if scn.options.bug_promises_at_formulation:", "if True:")()
    assert fn(None, types.SimpleNamespace(mode=Mode.COMMITTED)) is True


ENCODING_MUTANTS = [m for m in MUTANTS if m.target.startswith("promisecheck.encodings")
                    and isinstance(m.space, tuple) and not m.space[0].startswith("latency")]
"""The encoding's mutants on scenarios the relative search closes in seconds (the latency
ones' scenarios take minutes each)."""


def _relative_verdicts(key: str) -> dict[str, str]:
    from promisecheck.proofs.explicit import check_explicit
    from promisecheck.properties.claims import PROPERTIES
    return {v.property: str(v.status) for v in check_explicit(
        crosschecks.scenario(key), PROPERTIES, 100_000, budget=60, time_base="relative",
        certify_max_states=5_000)}


@pytest.mark.slow
@pytest.mark.parametrize("m", ENCODING_MUTANTS, ids=lambda m: m.name)
def test_relative_search_sees_an_encoding_mutant_and_never_proves_falsely(m: Mutant) -> None:
    """The relative-time search proves through the encoding's certificate (proofs/timeshift.py):
    with the encoding wrong, a property the shipped code violates must not come out proved,
    and some verdict must change (the certificate refuses a closure or a claim)."""
    key = m.space[0]
    shipped = _relative_verdicts(key)
    with applied(m):
        mutated = _relative_verdicts(key)
    false = [p for p, v in mutated.items() if v == "proved" and shipped[p] == "violated"]
    assert not false, (m.name, key, false)
    assert mutated != shipped, (m.name, key, "the mutant left every verdict as it was")
