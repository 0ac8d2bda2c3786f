"""encodings/formula_z3.py computes what model/formula.py computes, on every input."""
from __future__ import annotations

from typing import Callable, Hashable

import pytest
import z3
from hypothesis import example, given, settings
from hypothesis import strategies as st
from test_formula import (
    ATOMS,
    GOALS,
    LATE_AND,
    LATE_OR,
    NOW,
    P_A,
    STATIC_CASES,
    Case,
    active_views,
    ground_formulas,
    worlds,
)

from promisecheck.encodings.formula_z3 import OptTime, ZPromise, ZPromised, z3_formulable, z3_promised_times
from promisecheck.model.formula import (
    Atom,
    GAnd,
    GAtom,
    GNode,
    GNot,
    Promised,
    formulable,
    make_atom,
    promised_times,
)

LATE = ((LATE_OR, (frozenset(), 1, [(P_A, False, 0, True)])),
        (LATE_AND, (frozenset({P_A}), 1, [(P_A, True, 0, True)])))
"""The paper's satisfied formulas with a late promise (issue 17), as in test_formula.py."""

WIDTH = 12
LOOKAHEADS = (0, 1, 7, 31, 5000)

View = tuple[bool, int | None, int | None, frozenset[Hashable], frozenset[Hashable]]


def _bool(e: z3.BoolRef) -> bool:
    value = z3.simplify(e)
    assert z3.is_true(value) or z3.is_false(value), value
    return z3.is_true(value)


def _time(t: OptTime) -> int | None:
    if not _bool(t.has):
        return None
    value = z3.simplify(t.t)
    assert z3.is_bv_value(value), value
    return value.as_long()


def z3_view(zp: ZPromised) -> View:
    """The concrete value of an encoding whose inputs are all constants."""
    keys = lambda goals: frozenset(k for k, b in goals.items() if _bool(b))  # noqa: E731
    return (_bool(zp.sat), _time(zp.from_), _time(zp.until), keys(zp.from_goals),
            keys(zp.until_goals))


def py_view(p: Promised, key_of: Callable[[str], Hashable]) -> View:
    return (p.sat, p.from_, p.until, frozenset(map(key_of, p.from_goals)),
            frozenset(map(key_of, p.until_goals)))


def encode(g: GNode, facts, promises: list[tuple[Atom, bool, int, bool]], now: int,
           semantics: str) -> ZPromised:
    """The encoding with constants: promise i has key i and is present iff active."""
    table: dict[Atom, list[ZPromise]] = {}
    for i, (atom, negated, valid_at, active) in enumerate(promises):
        table.setdefault(atom, []).append(
            ZPromise(i, z3.BoolVal(active), negated, z3.BitVecVal(valid_at, WIDTH)))
    return z3_promised_times(g, lambda a: z3.BoolVal(a in facts), lambda a: table.get(a, []),
                             z3.BitVecVal(now, WIDTH), semantics)


def _case_promises(case: Case) -> tuple[frozenset[Atom], list[tuple[Atom, bool, int, bool]]]:
    facts, views = case.world()
    return facts, [(p.atom, p.negated, p.valid_at, True) for p in views]


@pytest.mark.parametrize("semantics", ["cx", "paper"])
@pytest.mark.parametrize("index", range(len(STATIC_CASES["cx"])),
                         ids=[c.id for c in STATIC_CASES["cx"]])
def test_static_example(index: int, semantics: str) -> None:
    case = STATIC_CASES[semantics][index]
    facts, promises = _case_promises(case)
    goals = [p.goal for p in case.world()[1]]
    got = z3_view(encode(case.node(), facts, promises, NOW, semantics))
    # the keys are promise positions; the table names the goals behind them
    got = got[:3] + tuple(frozenset(goals[k] for k in keys) for keys in got[3:])
    want = (case.want.sat, case.want.from_, case.want.until, frozenset(case.want.from_goals),
            frozenset(case.want.until_goals))
    assert got == want, (got, want)


def _agree(g: GNode, world, semantics: str) -> None:
    facts, now, promises = world
    views = active_views(promises)
    want_p = promised_times(g, facts, views, now, semantics)
    zp = encode(g, facts, promises, now, semantics)
    got, want = z3_view(zp), py_view(want_p, GOALS.index)
    assert got == want, (got, want, g)
    for lt in LOOKAHEADS:
        for enabled in (True, False):
            got_f = _bool(z3_formulable(zp, z3.BitVecVal(now, WIDTH), lt, semantics, enabled))
            want_f = formulable(want_p, now, lt, semantics, enabled)
            assert got_f == want_f, (lt, enabled, got_f, want_f, want_p)


@settings(max_examples=200, deadline=None)
@given(ground_formulas(), worlds())
def test_agrees_with_model_cx(g: GNode, world) -> None:
    _agree(g, world, "cx")


@settings(max_examples=200, deadline=None)
@given(ground_formulas(), worlds())
@example(*LATE[0])
@example(*LATE[1])
def test_agrees_with_model_paper(g: GNode, world) -> None:
    _agree(g, world, "paper")


def _symbolic(g: GNode, promises, semantics: str):
    """The encoding over variables: atom truth, presence and valid_at are free."""
    table: dict[Atom, list[ZPromise]] = {}
    for i, (atom, negated, _, _) in enumerate(promises):
        table.setdefault(atom, []).append(
            ZPromise(i, z3.Bool(f"present{i}"), negated, z3.BitVec(f"valid{i}", WIDTH)))
    value = lambda a: z3.Bool(f"{a[0]}({','.join(a[1])})")  # noqa: E731
    now = z3.BitVec("now", WIDTH)
    return z3_promised_times(g, value, lambda a: table.get(a, []), now, semantics), now


def _fix(zp: ZPromised, pairs) -> ZPromised:
    sub = lambda e: z3.substitute(e, *pairs)  # noqa: E731
    opt = lambda t: OptTime(sub(t.has), sub(t.t))  # noqa: E731
    return ZPromised(sub(zp.sat), opt(zp.from_), opt(zp.until),
                     {k: sub(b) for k, b in zp.from_goals.items()},
                     {k: sub(b) for k, b in zp.until_goals.items()})


@settings(max_examples=60, deadline=None)
@given(ground_formulas(), worlds(), st.sampled_from(["cx", "paper"]))
@example(*LATE[0], "paper")
@example(*LATE[1], "paper")
def test_symbolic_encoding_instantiates_to_model(g: GNode, world, semantics: str) -> None:
    """Built over variables first, so no value was folded in while building."""
    facts, now, promises = world
    zp, now_var = _symbolic(g, promises, semantics)
    pairs = [(now_var, z3.BitVecVal(now, WIDTH))]
    for i, (_, _, valid_at, active) in enumerate(promises):
        pairs += [(z3.Bool(f"present{i}"), z3.BoolVal(active)),
                  (z3.BitVec(f"valid{i}", WIDTH), z3.BitVecVal(valid_at, WIDTH))]
    pairs += [(z3.Bool(f"{a[0]}({','.join(a[1])})"), z3.BoolVal(a in facts)) for a in ATOMS]
    got = z3_view(_fix(zp, pairs))
    want = py_view(promised_times(g, facts, active_views(promises), now, semantics), GOALS.index)
    assert got == want, (got, want, g)


def _has_quantifier(e: z3.ExprRef) -> bool:
    seen: set[int] = set()
    todo = [e]
    while todo:
        x = todo.pop()
        if x.get_id() in seen:
            continue
        seen.add(x.get_id())
        if z3.is_quantifier(x):
            return True
        todo.extend(x.children())
    return False


def test_output_is_quantifier_free_and_shared() -> None:
    p = GAtom(make_atom("p"))
    shared = GAnd((GNot(p), p))
    g = GAnd((shared, GNot(shared), shared))
    zp, _ = _symbolic(g, [(make_atom("p"), False, 0, True), (make_atom("p"), True, 0, True)],
                      "cx")
    terms = [zp.sat, zp.from_.has, zp.from_.t, zp.until.has, zp.until.t,
             *zp.from_goals.values(), *zp.until_goals.values()]
    assert not any(_has_quantifier(t) for t in terms), terms
    assert set(zp.from_goals) <= {0, 1} and set(zp.until_goals) <= {0, 1}, zp


@pytest.mark.parametrize("semantics,now,from_,lt,want", [
    ("paper", 2040, 2047, 100, True),
    ("cx", 2040, 2047, 100, True),
    ("cx", 2040, 2047, 7, False),
    ("cx", 2047, 2047, 1, True),
    ("paper", 2047, 2047, 0, True),
    ("cx", 2047, 2047, 0, False),
], ids=["paper-no-wrap", "cx-no-wrap", "cx-strict", "cx-lt1-top", "paper-lt0", "cx-lt0"])
def test_formulable_at_the_top_of_the_range(semantics: str, now: int, from_: int, lt: int,
                                            want: bool) -> None:
    width = 11  # 2047 is the largest time
    zp = ZPromised(z3.BoolVal(False), OptTime(z3.BoolVal(True), z3.BitVecVal(from_, width)),
                   OptTime(z3.BoolVal(False), z3.BitVecVal(0, width)), {}, {})
    got = _bool(z3_formulable(zp, z3.BitVecVal(now, width), lt, semantics))
    assert got == want, (got, want)
    py = formulable(Promised(False, from_, None), now, lt, semantics)
    assert py == want, (py, want)
