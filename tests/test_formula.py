"""Tests of model/formula.py and cli/formula.py against docs/cx.md §5 and docs/cx.md §6."""
from __future__ import annotations

import json
from dataclasses import dataclass

import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from promisecheck.cli.formula import answer, answer_text, load_json
from promisecheck.model import formula as fm
from promisecheck.model.errors import InputError
from promisecheck.model.formula import (
    And,
    CxTracker,
    Equals,
    Exists,
    Forall,
    Imply,
    Not,
    Or,
    Pred,
    Promised,
    PromiseView,
    atoms,
    check_predicates,
    formulable,
    free_variables,
    ground,
    holds,
    make_atom,
    parse_formula,
    promised_times,
    substitute,
    to_pddl,
)

NOW = 1000
AGENT = "WALL-E"


def goal(name: str) -> str:
    return f"{name}@{AGENT}"


def promise(spec: str) -> PromiseView:
    """'p1 +1030 G1' is a positive promise on p1 valid at 1030 by G1@WALL-E; '-' negated."""
    text, when, by = spec.split()
    name, _, args = text.partition("(")
    atom = make_atom(name, args.rstrip(")").split(",") if args else ())
    return PromiseView(atom, when.startswith("-"), int(when[1:]), goal(by))


def fact(text: str):
    name, _, args = text.partition("(")
    return make_atom(name, args.rstrip(")").split(",") if args else ())


@dataclass(frozen=True)
class Case:
    """One row of docs/cx.md §5.6: formula, facts true now, active promises, and the expected values."""
    id: str
    formula: str
    facts: tuple[str, ...]
    promises: tuple[str, ...]
    want: Promised
    objects: tuple[tuple[str, tuple[str, ...]], ...] = ()

    def node(self) -> fm.GNode:
        return ground(parse_formula(self.formula), dict(self.objects))

    def world(self):
        return frozenset(map(fact, self.facts)), [promise(p) for p in self.promises]


def P(sat: bool, f: int | None, fg: str, u: int | None, ug: str) -> Promised:
    """Expected values; goal lists as 'G1 G2'."""
    return Promised(sat, f, u, tuple(map(goal, fg.split())), tuple(map(goal, ug.split())))


THINGS = (("thing", ("A", "B")),)
_ROWS = [
    # id, formula, facts, promises, cx, paper
    ("ex1-and-max", "(and (p1) (p2) (p3))", ("p3",), ("p1 +1030 G1", "p2 +1010 G2", "p3 -1020 G1"),
     P(False, 1030, "G1 G2", None, ""), P(False, 1030, "G1 G2", NOW, "")),
    ("ex2-and-unpromised-child", "(and (a1) (a2))", (), ("a1 +1010 G1",),
     P(False, None, "", None, ""), P(False, None, "", NOW, "")),
    ("ex3-or-min", "(or (b1) (b2))", (), ("b1 +1030 G1", "b2 +1010 G2"),
     P(False, 1010, "G2", None, ""), P(False, 1010, "G2", NOW, "")),
    ("ex4-not-from-is-child-until", "(not (c1))", ("c1",), ("c1 -1020 G1",),
     P(False, 1020, "G1", None, ""), P(False, 1020, "G1", NOW, "")),
    ("ex5-not-until-is-child-from", "(not (d1))", (), ("d1 +1030 G1",),
     P(True, None, "", 1030, "G1"), P(True, NOW, "", 1030, "G1")),
    ("ex6-and-until-min", "(and (e1) (e2))", ("e1", "e2"), ("e1 -1020 G1", "e2 -1015 G2"),
     P(True, None, "", 1015, "G2"), P(True, NOW, "", 1015, "G2")),
    ("ex7-and-until-needs-every-child", "(and (f1) (f2))", ("f1", "f2"), ("f1 -1020 G1",),
     P(True, None, "", None, ""), P(True, NOW, "", 1020, "G1")),
    ("ex8-or-until-goals-bug-empty", "(or (g1) (g2))", ("g1", "g2"),
     ("g1 -1020 G1", "g2 -1015 G2"),
     P(True, None, "", 1020, ""), P(True, NOW, "", 1020, "G1 G2")),
    ("ex9-or-until-goals-bug-unsat-child", "(or (h1) (h2) (h3))", ("h1", "h2"),
     ("h1 -1020 G1", "h2 -1015 G2", "h3 -1011 G3"),
     P(True, None, "", 1020, "G3"), P(True, NOW, "", 1020, "G1 G2")),
    ("ex10-or-until-unpromised-sat-child", "(or (i1) (i2))", ("i1", "i2"), ("i1 -1020 G1",),
     P(True, None, "", None, ""), P(True, NOW, "", None, "")),
    ("ex11-not-redundant-promise", "(not (j1))", ("j1",), ("j1 +1012 G2",),
     P(False, None, "", 1012, "G2"), P(False, None, "", NOW, "")),
    ("ex12-exists-never-promised", "(exists (?x - thing) (k ?x))", (), ("k(A) +1010 G1",),
     P(False, None, "", None, ""), P(False, 1010, "G1", NOW, "")),
    ("ex12-forall-never-promised", "(forall (?x - thing) (k ?x))", (), ("k(A) +1010 G1",),
     P(False, None, "", None, ""), P(False, None, "", NOW, "")),
    ("ex13-and-with-negation", "(and (l1) (not (l2)))", ("l2",), ("l1 +1030 G1", "l2 -1010 G2"),
     P(False, 1030, "G1 G2", None, ""), P(False, 1030, "G1 G2", NOW, "")),
    ("ex14-and-min-per-atom", "(and (m1) (m2))", (),
     ("m1 +1010 G1", "m1 +1005 G2", "m2 +1020 G3"),
     P(False, 1020, "G2 G3", None, ""), P(False, 1020, "G2 G3", NOW, "")),
]
STATIC_CASES = {
    "cx": [Case(r[0], r[1], r[2], r[3], r[4], THINGS) for r in _ROWS],
    "paper": [Case(r[0], r[1], r[2], r[3], r[5], THINGS) for r in _ROWS],
}


@pytest.mark.parametrize("case", STATIC_CASES["cx"], ids=lambda c: c.id)
def test_static_example_cx(case: Case) -> None:
    facts, promises = case.world()
    got = promised_times(case.node(), facts, promises, NOW, "cx")
    assert got == case.want, (got, case.want)


@pytest.mark.parametrize("case", STATIC_CASES["paper"], ids=lambda c: c.id)
def test_static_example_paper(case: Case) -> None:
    facts, promises = case.world()
    got = promised_times(case.node(), facts, promises, NOW, "paper")
    assert got == case.want, (got, case.want)


@pytest.mark.parametrize("case", STATIC_CASES["cx"], ids=lambda c: c.id)
def test_fresh_tracker_is_static_cx_on_examples(case: Case) -> None:
    facts, promises = case.world()
    got = CxTracker(case.node()).update(facts, promises, NOW)
    assert got == case.want, (got, case.want)


def test_top_level_atom_is_wrapped_in_a_conjunction() -> None:
    """docs/cx.md §5.1: a lone true atom with a positive promise has no F, a false one has."""
    g = fm.GAtom(make_atom("p"))
    promises = [promise("p +1010 G1")]
    got = promised_times(g, {make_atom("p")}, promises, NOW, "cx")
    assert got == P(True, None, "", None, ""), got
    got = promised_times(g, frozenset(), promises, NOW, "cx")
    assert got == P(False, 1010, "G1", None, ""), got
    got = promised_times(fm.GNot(g), {make_atom("p")}, promises, NOW, "cx")
    assert got == P(False, None, "", 1010, "G1"), got


def test_equal_times_first_promise_wins() -> None:
    g = fm.GAnd((fm.GAtom(make_atom("p")), fm.GAtom(make_atom("q"))))
    for order in (["p +1010 G1", "p +1010 G2"], ["p +1010 G2", "p +1010 G1"]):
        got = promised_times(g, {make_atom("q")}, [promise(s) for s in order], NOW, "cx")
        assert got.from_goals == (goal(order[0].split()[2]),), (got, order)


def test_inactive_promises_are_the_callers_business() -> None:
    """Only the promises passed in count; an empty list gives no times."""
    g = parse_formula("(and (p) (q))")
    got = promised_times(ground(g, {}), frozenset(), [], NOW, "cx")
    assert got == P(False, None, "", None, ""), got


# --- dynamic examples (docs/cx.md §5.6 examples 15-18, §5.4) --------------------------------

def _track(formula: str, steps: list[tuple[tuple[str, ...], tuple[str, ...]]]) -> list[Promised]:
    tracker = CxTracker(ground(parse_formula(formula), {}))
    return [tracker.update(frozenset(map(fact, fs)), [promise(p) for p in ps], NOW)
            for fs, ps in steps]


O_PROMISES = ("o1 +1010 G1", "o2 +1020 G2")


def test_ex15_and_from_drops_to_remaining_child() -> None:
    start, after = _track("(and (o1) (o2))", [((), O_PROMISES), (("o2",), O_PROMISES)])
    assert start == P(False, 1020, "G1 G2", None, ""), start
    assert after == P(False, 1010, "G1", None, ""), after


def test_ex16_satisfied_conjunction_keeps_stale_from() -> None:
    steps = [((), O_PROMISES), (("o2",), O_PROMISES), (("o1", "o2"), O_PROMISES)]
    got = _track("(and (o1) (o2))", steps)[-1]
    assert got == P(True, 1010, "G1", None, ""), got
    static = promised_times(ground(parse_formula("(and (o1) (o2))"), {}),
                            frozenset(map(fact, ("o1", "o2"))), list(map(promise, O_PROMISES)),
                            NOW, "cx")
    assert static == P(True, None, "", None, ""), static


def test_ex16_stale_from_is_visible_through_negation() -> None:
    steps = [((), O_PROMISES), (("o2",), O_PROMISES), (("o1", "o2"), O_PROMISES)]
    got = _track("(not (and (o1) (o2)))", steps)[-1]
    assert got == P(False, None, "", 1010, "G1"), got


R_PROMISES = ("r1 -1015 G1", "r2 -1020 G2")


def test_ex17_and_until_lost_when_minimal_child_loses_promise() -> None:
    start, after = _track("(and (r1) (r2))", [(("r1", "r2"), R_PROMISES),
                                              (("r1", "r2"), R_PROMISES[1:])])
    assert start == P(True, None, "", 1015, "G1"), start
    assert after == P(True, None, "", None, ""), after


def test_ex17_paper_takes_remaining_minimum() -> None:
    g = ground(parse_formula("(and (r1) (r2))"), {})
    got = promised_times(g, frozenset(map(fact, ("r1", "r2"))), [promise(R_PROMISES[1])], NOW,
                         "paper")
    assert got == P(True, NOW, "", 1020, "G2"), got


def test_ex17_order_dependence_other_child_loses_promise() -> None:
    """docs/cx.md §5.4: had the other child lost its promise, U would have stayed at the minimum."""
    steps = [(("r1", "r2"), R_PROMISES), (("r1", "r2"), R_PROMISES[:1])]
    got = _track("(and (r1) (r2))", steps)[-1]
    assert got == P(True, None, "", 1015, "G1"), got
    g = ground(parse_formula("(and (r1) (r2))"), {})
    static = promised_times(g, frozenset(map(fact, ("r1", "r2"))), [promise(R_PROMISES[0])],
                            NOW, "cx")
    assert static == P(True, None, "", None, ""), static


def test_ex18_goal_list_stale_when_time_unchanged() -> None:
    zs = ("z1 +1010 G1", "z2 +1020 G2")
    start, after = _track("(and (z1) (z2))", [((), zs), (("z1",), zs)])
    assert start == P(False, 1020, "G1 G2", None, ""), start
    assert after == P(False, 1020, "G1 G2", None, ""), after
    g = ground(parse_formula("(and (z1) (z2))"), {})
    static = promised_times(g, {fact("z1")}, list(map(promise, zs)), NOW, "cx")
    assert static == P(False, 1020, "G2", None, ""), static


def test_predicate_keeps_stale_goal_while_an_equal_time_remains() -> None:
    """docs/cx.md §5.2: removal falls back only when no promise with exactly the stored time remains."""
    first, second = ("p +1010 G1", "p +1010 G2"), ("p +1010 G2",)
    got = _track("(and (p) (q))", [(("q",), first), (("q",), second)])
    assert got[-1] == P(False, 1010, "G1", None, ""), got


def test_predicate_picks_up_next_best_promise() -> None:
    got = _track("(and (p) (q))", [(("q",), ("p +1010 G1", "p +1015 G2")),
                                   (("q",), ("p +1015 G2",))])
    assert got[-1] == P(False, 1015, "G2", None, ""), got


def test_disjunction_from_cleared_when_satisfied() -> None:
    ps = ("b1 +1010 G1",)
    got = _track("(or (b1) (b2))", [((), ps), (("b2",), ps)])
    assert got == [P(False, 1010, "G1", None, ""), P(True, None, "", None, "")], got


# --- the lookahead test (docs/cx.md §6) ----------------------------------------------------------------

LOOKAHEAD_CASES = [
    # id, sat, now, from, lookahead, cx, paper
    ("from1010-lt11-passes", False, 1000, 1010, 11, True, True),
    ("from1010-lt10-cx-fails", False, 1000, 1010, 10, False, True),
    ("from1010-lt9-both-fail", False, 1000, 1010, 9, False, False),
    ("now1011-past-promise", False, 1011, 1010, 11, False, True),
    ("no-from-fails", False, 1000, None, 100, False, False),
    ("lt1-from-now-passes", False, 1000, 1000, 1, True, True),
    ("lt0-from-now-cx-fails", False, 1000, 1000, 0, False, True),
    ("lt0-sat-passes", True, 1000, None, 0, True, True),
]


@pytest.mark.parametrize("sat,now,from_,lt,cx,paper", [c[1:] for c in LOOKAHEAD_CASES],
                         ids=[c[0] for c in LOOKAHEAD_CASES])
def test_lookahead(sat: bool, now: int, from_: int | None, lt: int, cx: bool, paper: bool) -> None:
    p = Promised(sat, from_, None)
    got = (formulable(p, now, lt, "cx"), formulable(p, now, lt, "paper"))
    assert got == (cx, paper), (got, (cx, paper))


def test_lookahead_without_promises_is_sat() -> None:
    for sem in ("cx", "paper"):
        got = [formulable(Promised(s, 1005, None), NOW, 30, sem, promises_enabled=False)
               for s in (False, True)]
        assert got == [False, True], (sem, got)


# --- parsing --------------------------------------------------------------------------------

def test_parse_normalises_case_and_drops_comments() -> None:
    text = """; precondition of DELIVER
    (AND (Robot-At ?R base)   ; where
         (not (Storage-Is-Full))
         (= ?r WALL-E))"""
    got = parse_formula(text)
    want = And((Pred("robot-at", ("?r", "BASE")), Not(Pred("storage-is-full", ())),
                Equals("?r", "WALL-E")))
    assert got == want, (got, want)


def test_parse_quantifiers_imply_and_typed_lists() -> None:
    got = parse_formula("(forall (?a ?b - robot ?c) (imply (p ?a) (exists (?d - loc) (q ?d))))")
    want = Forall((("?a", "robot"), ("?b", "robot"), ("?c", "object")),
                  Imply(Pred("p", ("?a",)), Exists((("?d", "loc"),), Pred("q", ("?d",)))))
    assert got == want, (got, want)


def test_parse_drops_temporal_qualifiers() -> None:
    got = parse_formula("(and (at start (p)) (over all (q)) (at end (r)) (at ROBOT BASE))")
    want = And((Pred("p", ()), Pred("q", ()), Pred("r", ()), Pred("at", ("ROBOT", "BASE"))))
    assert got == want, (got, want)


def test_parse_empty_connectives() -> None:
    got = [holds(ground(parse_formula(t), {}), frozenset()) for t in ("(and)", "(or)")]
    assert got == [True, False], got


PARSE_ERRORS = [
    # id, text, line, column, fragment
    ("empty", "   ", 1, 4, "expected a formula, got end of input"),
    ("only-comment", "; nothing\n", 2, 1, "expected a formula"),
    ("unclosed", "(and (p)\n  (q)", 1, 1, "unbalanced parentheses"),
    ("unclosed-inner", "(and (p)\n  (q", 2, 3, "never closed"),
    ("extra-close", "(p))", 1, 4, "unbalanced parentheses"),
    ("trailing", "(p) (q)", 1, 5, "expected end of input"),
    ("bare-name", "(and p)", 1, 6, "write (p) for a predicate"),
    ("unknown-connective", "(and\n  (xor (p) (q)))", 2, 4, "unknown connective 'xor'"),
    ("implies-hint", "(implies (p) (q))", 1, 2, "did you mean 'imply'"),
    ("not-arity", "(and (q)\n (not (p) (q)))", 2, 2, "'not' takes exactly 1 formula, got 2"),
    ("not-empty", "(not)", 1, 1, "'not' takes exactly 1 formula, got 0"),
    ("imply-arity", "(imply (p))", 1, 1, "'imply' takes exactly 2 formulas, got 1"),
    ("equals-arity", "(= ?x)", 1, 1, "'=' takes exactly 2 terms, got 1"),
    ("empty-parens", "()", 1, 2, "after '(', got ')'"),
    ("missing-type", "(exists (?x - ) (p ?x))", 1, 15, "expected a type name after '-'"),
    ("type-is-variable", "(exists (?x - ?y - t) (p ?x))", 1, 15, "expected a type name"),
    ("dash-first", "(forall (- t) (p))", 1, 10, "expected a variable before '- type'"),
    ("not-a-variable", "(forall (x - t) (p x))", 1, 10, "expected a variable (?name)"),
    ("no-parameters", "(forall () (p))", 1, 9, "at least one variable"),
    ("duplicate-variable", "(forall (?x ?x) (p))", 1, 13, "declared twice"),
    ("no-parameter-list", "(exists ?x (p ?x))", 1, 9, "expected a parameter list"),
    ("quantifier-two-bodies", "(exists (?x) (p ?x) (q))", 1, 1, "exactly 1 formula, got 2"),
    ("nested-term", "(p (q))", 1, 4, "expected a term"),
    ("variable-as-predicate", "(?p a)", 1, 2, "unknown connective '?p'"),
]


@pytest.mark.parametrize("text,line,column,fragment", [c[1:] for c in PARSE_ERRORS],
                         ids=[c[0] for c in PARSE_ERRORS])
def test_parse_error(text: str, line: int, column: int, fragment: str) -> None:
    with pytest.raises(InputError) as caught:
        parse_formula(text, source="goals.clp")
    got = (caught.value.line, caught.value.column)
    assert got == (line, column), (got, (line, column), str(caught.value))
    assert fragment in str(caught.value), (fragment, str(caught.value))
    assert str(caught.value).startswith(f"goals.clp:{line}:{column}: "), str(caught.value)


def test_parse_error_positions_are_offset() -> None:
    with pytest.raises(InputError) as caught:
        parse_formula("(and (p)\n (xor))", source="x.clp", line=10, column=5)
    assert (caught.value.line, caught.value.column) == (11, 3), str(caught.value)
    with pytest.raises(InputError) as caught:
        parse_formula("(and (xor))", source="x.clp", line=10, column=5)
    assert (caught.value.line, caught.value.column) == (10, 11), str(caught.value)


def test_parse_deep_nesting_is_an_input_error() -> None:
    with pytest.raises(InputError):
        parse_formula("(not " * 5000 + "(p)" + ")" * 5000)


# --- variables, grounding and truth ---------------------------------------------------------

def test_free_variables_and_substitute_respect_binding() -> None:
    f = parse_formula("(and (p ?x ?y) (exists (?x - t) (q ?x ?z)) (= ?y C))")
    assert free_variables(f) == {"?x", "?y", "?z"}, free_variables(f)
    got = substitute(f, {"?X": "a", "?z": "b"})
    want = parse_formula("(and (p A ?y) (exists (?x - t) (q ?x B)) (= ?y C))")
    assert got == want, (got, want)
    assert free_variables(got) == {"?y"}, free_variables(got)


def test_ground_expands_quantifiers_and_imply() -> None:
    f = parse_formula("(forall (?r - robot ?l) (imply (at ?r ?l) (free ?l)))")
    got = ground(f, {"Robot": ["wall-e"], "loc": ["BASE", "DEPOT"]})
    at = lambda r, l: fm.GAtom(make_atom("at", (r, l)))  # noqa: E731
    free = lambda l: fm.GAtom(make_atom("free", (l,)))  # noqa: E731
    want = fm.GForall(tuple(fm.GOr((fm.GNot(at("WALL-E", l)), free(l)))
                         for l in ("WALL-E", "BASE", "DEPOT")))
    assert got == want, (got, want)


def test_ground_with_binding_and_object_type() -> None:
    f = parse_formula("(and (p ?r) (exists (?o - object) (= ?o ?r)))")
    got = ground(f, {"robot": ["R1"], "box": ["B1", "R1"]}, {"?r": "r1"})
    want = fm.GAnd((fm.GAtom(("p", ("R1",))), fm.GExists((fm.GEq("R1", "R1"), fm.GEq("B1", "R1")))))
    assert got == want, (got, want)
    assert holds(got, {("p", ("R1",))}), got


@pytest.mark.parametrize("text,fragment,column", [
    ("(and (q) (p ?x))", "unbound variable ?x", 10),
    ("(exists (?x - robt) (p ?x))", "unknown type 'robt'", 1),
], ids=["unbound-variable", "unknown-type"])
def test_ground_errors_name_the_position(text: str, fragment: str, column: int) -> None:
    with pytest.raises(InputError) as caught:
        ground(parse_formula(text, source="f.pddl"), {"robot": ["R1"]}, source="f.pddl")
    assert fragment in str(caught.value), str(caught.value)
    assert str(caught.value).startswith(f"f.pddl:1:{column}:"), str(caught.value)


def test_check_predicates() -> None:
    f = parse_formula("(and (robot-at ?r ?l)\n (Self ?r ?l))", source="d.pddl")
    check_predicates(parse_formula("(robot-at ?r ?l)"), {"robot-at": 2})
    with pytest.raises(InputError) as caught:
        check_predicates(f, {"robot-at": 2}, source="d.pddl")
    assert str(caught.value).startswith("d.pddl:2:2: unknown predicate 'self'"), str(caught.value)
    with pytest.raises(InputError) as caught:
        check_predicates(f, {"robot-at": 2, "self": 1}, source="d.pddl")
    assert "predicate self takes 1 arguments, got 2" in str(caught.value), str(caught.value)


def test_atoms_and_holds() -> None:
    g = ground(parse_formula("(or (not (p A)) (forall (?x - t) (q ?x)) (= A B))"),
               {"t": ["A", "B"]})
    assert atoms(g) == {("p", ("A",)), ("q", ("A",)), ("q", ("B",))}, atoms(g)
    got = [holds(g, facts) for facts in (set(), {("p", ("A",))},
                                         {("p", ("A",)), ("q", ("A",)), ("q", ("B",))})]
    assert got == [True, False, True], got


# --- random formulas (shared with test_formula_z3.py) ---------------------------------------

ATOMS = (("p", ("A",)), ("p", ("B",)), ("q", ()), ("r", ("A", "B")))
GOALS = tuple(f"G{i}@{AGENT}" for i in range(8))


def ground_formulas(depth: int = 3) -> st.SearchStrategy[fm.GNode]:
    """Ground formulas of nesting depth at most depth over ATOMS and two equalities."""
    leaves = st.one_of(st.sampled_from(ATOMS).map(fm.GAtom),
                       st.sampled_from((fm.GEq("A", "A"), fm.GEq("A", "B"))))
    if depth == 0:
        return leaves
    sub = ground_formulas(depth - 1)
    kids = st.lists(sub, max_size=3).map(tuple)
    return st.one_of(leaves, leaves, sub.map(fm.GNot), kids.map(fm.GAnd), kids.map(fm.GOr),
                     kids.map(fm.GForall), kids.map(fm.GExists))


@st.composite
def worlds(draw, now: st.SearchStrategy[int] = st.integers(0, 2000)):
    """(facts, now, [(atom, negated, valid_at, active)]); promise i is by GOALS[i]."""
    t = draw(now)
    times = st.one_of(st.sampled_from((0, 1, 5, 10, 30)), st.integers(-3, 30))
    item = st.tuples(st.sampled_from(ATOMS), st.booleans(), times.map(lambda d: max(0, t + d)),
                     st.booleans())
    facts = draw(st.frozensets(st.sampled_from(ATOMS)))
    return facts, t, draw(st.lists(item, max_size=len(GOALS)))


def active_views(promises) -> list[PromiseView]:
    return [PromiseView(a, neg, t, GOALS[i]) for i, (a, neg, t, active) in enumerate(promises)
            if active]


@settings(max_examples=200, deadline=None)
@given(ground_formulas(), worlds())
def test_fresh_tracker_is_static_cx(g: fm.GNode, world) -> None:
    facts, now, promises = world
    views = active_views(promises)
    tracker = CxTracker(g)
    got = tracker.update(facts, views, now)
    want = promised_times(g, facts, views, now, "cx")
    assert got == want, (got, want)
    again = tracker.update(facts, views, now)
    assert again == want, (again, want)


P_A = ("p", ("A",))
LATE_OR = fm.GOr((fm.GAtom(P_A), fm.GEq("A", "A")))
"""Satisfied by its equality while (p A) is false and promised at 0 < now = 1 (issue 17)."""
LATE_AND = fm.GNot(fm.GAnd((fm.GAtom(P_A), fm.GAtom(("q", ())))))
"""Satisfied: (q) is false while (p A) is true with a late negated promise at 0 < now = 1."""


@settings(max_examples=200, deadline=None)
@given(ground_formulas(), worlds())
@example(LATE_OR, (frozenset(), 1, [(P_A, False, 0, True)]))
@example(LATE_AND, (frozenset({P_A}), 1, [(P_A, True, 0, True)]))
def test_paper_not_is_complement(g: fm.GNode, world) -> None:
    facts, now, promises = world
    p = promised_times(g, facts, active_views(promises), now, "paper")
    n = promised_times(fm.GNot(g), facts, active_views(promises), now, "paper")
    got = (n.sat, n.from_, n.until, n.from_goals, n.until_goals)
    want = (not p.sat, p.until, p.from_, p.until_goals, p.from_goals)
    assert got == want, (got, want)
    assert p.sat == holds(g, facts), (p, g)
    assert (p.from_ == now) >= p.sat, p


def test_paper_satisfied_or_is_from_now_and_names_no_promiser() -> None:
    """A satisfied formula holds now (From = now, the paper's note on a satisfied precondition),
    whatever late promise a false disjunct has: no promiser is named."""
    got = promised_times(LATE_OR, frozenset(), [PromiseView(P_A, False, 0, "G0@X")], 1, "paper")
    assert got == Promised(True, 1, None), got


def test_paper_unsatisfied_and_is_until_now_and_names_no_promiser() -> None:
    """Dually, a false conjunction is no longer satisfied now, not at the late negated promise
    of a true conjunct; through the negation the satisfied formula has From = now."""
    views = [PromiseView(P_A, True, 0, "G0@X")]
    got = promised_times(LATE_AND.child, frozenset({P_A}), views, 1, "paper")
    assert got == Promised(False, None, 1), got
    got = promised_times(LATE_AND, frozenset({P_A}), views, 1, "paper")
    assert got == Promised(True, 1, None), got


def test_paper_satisfied_or_inside_and_adds_no_goal() -> None:
    """The satisfied disjunct of a promised conjunction adds no promiser to its From goals."""
    g = fm.GAnd((LATE_OR, fm.GAtom(("q", ()))))
    views = [PromiseView(P_A, False, 0, "G0@X"), PromiseView(("q", ()), False, 5, "G1@X")]
    got = promised_times(g, frozenset(), views, 1, "paper")
    assert got == Promised(False, 5, 1, ("G1@X",), ()), got


def formulas(depth: int = 3) -> st.SearchStrategy:
    """Parsed-style formulas over variables ?x, ?y and constants A, B."""
    terms = st.sampled_from(("?x", "?y", "A", "B"))
    leaf = st.one_of(st.builds(Pred, st.sampled_from(("p", "q")), st.tuples(terms)),
                     st.builds(Equals, terms, terms))
    if depth == 0:
        return leaf
    sub = formulas(depth - 1)
    kids = st.lists(sub, max_size=3).map(tuple)
    params = st.sampled_from(((("?x", "t"),), (("?x", "t"), ("?y", "object"))))
    return st.one_of(leaf, sub.map(Not), kids.map(And), kids.map(Or), st.builds(Imply, sub, sub),
                     st.builds(Forall, params, sub), st.builds(Exists, params, sub))


@settings(max_examples=200, deadline=None)
@given(formulas())
def test_to_pddl_round_trips(f) -> None:
    got = parse_formula(to_pddl(f))
    assert got == f, (got, f, to_pddl(f))


# --- the formula command --------------------------------------------------------------------

def _request(**fields) -> dict:
    base = {"now": NOW, "formula": "(and (p1) (p2) (p3))", "facts": [["p3"]],
            "promises": [{"atom": ["p1"], "valid_at": 1030, "goal": goal("G1")},
                         {"atom": ["p2"], "valid_at": 1010, "goal": goal("G2")},
                         {"atom": ["p3"], "negated": True, "valid_at": 1020, "goal": goal("G1")}],
            "lookahead": 31}
    return {k: v for k, v in {**base, **fields}.items() if v is not None}


def test_answer_example1_both_semantics() -> None:
    got = answer(_request())
    want = {"satisfied": False, "from": 1030, "until": None, "from_goals": [goal("G1"), goal("G2")],
            "until_goals": [], "formulable": True}
    assert got == want, (got, want)
    got = answer(_request(semantics="paper", lookahead=30))
    want = {**want, "until": NOW, "formulable": True}
    assert got == want, (got, want)
    got = answer(_request(lookahead=30))["formulable"]
    assert got is False, got


def test_answer_defaults_and_objects() -> None:
    got = answer({"now": 5, "formula": "(exists (?x - thing) (k ?x))",
                  "objects": {"thing": ["a", "b"]}, "facts": [["K", "b"]]})
    want = {"satisfied": True, "from": None, "until": None, "from_goals": [],
            "until_goals": [], "formulable": True}
    assert got == want, (got, want)


@pytest.mark.parametrize("fields,fragment", [
    ({"formula": None}, "request: missing key 'formula'"),
    ({"now": None}, "request: missing key 'now'"),
    ({"now": -1}, "now: expected a non-negative integer, got an integer -1"),
    ({"now": True}, "now: expected a non-negative integer, got a boolean"),
    ({"lookahead": 1.5}, "lookahead: expected a non-negative integer, got a number 1.5"),
    ({"semantics": "clips"}, "semantics: expected 'cx' or 'paper', got a string 'clips'"),
    ({"formula": 3}, "formula: expected a PDDL formula as a string"),
    ({"facts": [["p1", 3]]}, "facts[0][1]: expected a name"),
    ({"facts": [[]]}, "facts[0]: expected a non-empty list"),
    ({"objects": {"t": "A"}}, "objects.t: expected a list of names, got a string"),
    ({"promises": [{"atom": ["p"], "valid_at": 1}]}, "promises[0]: missing key 'goal'"),
    ({"promises": [{"atom": ["p"], "valid_at": -3, "goal": "G"}]}, "promises[0].valid_at"),
    ({"promises": [{"atom": ["p"], "valid_at": 3, "goal": "G", "negated": 1}]},
     "promises[0].negated: expected true or false"),
    ({"promises": [{"atom": ["p"], "valid_at": 3, "goal": "G", "sign": "+"}]},
     "promises[0].sign: unknown key 'sign'"),
    ({"extra": 1}, "extra: unknown key 'extra'"),
    ({"formula": "(and (p ?x))"}, "unbound variable ?x"),
], ids=["missing-formula", "missing-now", "negative-now", "bool-now", "float-lookahead",
        "bad-semantics", "formula-not-string", "fact-arg-not-name", "empty-fact",
        "objects-not-list", "promise-missing-goal", "negative-valid-at", "negated-not-bool",
        "promise-unknown-key", "unknown-key", "unbound-variable"])
def test_answer_rejects(fields: dict, fragment: str) -> None:
    request = _request(**fields)
    for key, value in fields.items():
        if value is None:
            request.pop(key, None)
    with pytest.raises(InputError) as caught:
        answer(request, source="req.json")
    assert fragment in str(caught.value), (fragment, str(caught.value))
    assert str(caught.value).startswith("req.json"), str(caught.value)


def test_answer_text_round_trip() -> None:
    got = json.loads(answer_text(json.dumps(_request()), "req.json"))
    assert got == answer(_request()), got


@pytest.mark.parametrize("text,line,column,fragment", [
    ('{"now": 1000,\n "formula": "(p)",\n}', 3, 1, "invalid JSON"),
    ('{"now": 1000, "now": 1}', 1, 15, "duplicate key 'now'"),
    ('{"now": 1000, "formula": "(p)"} x', 1, 33, "expected end of input"),
    ('', 1, 1, "invalid JSON"),
    ('{"now": 1000,\n  "formula": "(and (p) (q)"}', 2, 15, "never closed"),
    ('{"now": 1000,\n  "formula": "(and (p) (xor))"}', 2, 25, "unknown connective 'xor'"),
    ('{"now": 1000,\n  "formula": "(p)",\n    "nw": 3}', 3, 5, "nw: unknown key 'nw'"),
    ('{"now": "soon",\n "formula": "(p)"}', 1, 9, "now: expected a non-negative integer"),
    ('{"formula": "(p)", "now": 1,\n "promises": [{"atom": ["p"], "goal": "G",\n'
     '  "valid_at": -1}]}', 3, 15, "promises[0].valid_at: expected a non-negative integer"),
    ('[1]', 1, 1, "request: expected an object"),
], ids=["json-syntax", "duplicate-key", "trailing-text", "empty", "formula-unbalanced",
        "formula-connective", "unknown-key", "wrong-type", "nested-field", "not-an-object"])
def test_answer_text_errors_name_line_and_column(text: str, line: int, column: int,
                                                 fragment: str) -> None:
    with pytest.raises(InputError) as caught:
        answer_text(text, "req.json")
    got = (caught.value.line, caught.value.column)
    assert got == (line, column), (got, (line, column), str(caught.value))
    assert fragment in str(caught.value), (fragment, str(caught.value))


def test_formula_with_escapes_reports_positions_in_the_formula() -> None:
    text = '{"now": 1, "formula": "(and\\n  (xor))"}'
    with pytest.raises(InputError) as caught:
        answer_text(text, "req.json")
    assert str(caught.value).startswith("req.json (formula):2:4: unknown connective"), \
        str(caught.value)


def test_load_json_spans() -> None:
    value, where = load_json('{"a": [1, {"b": 2}]}')
    assert value == {"a": [1, {"b": 2}]}, value
    assert where.position(("a", 1, "b")) == (1, 17), where.spans
