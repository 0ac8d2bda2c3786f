"""Boundaries of From/Until the random tests do not pin (issue 17): ties against strictly
earlier times in the CX tracker's history-dependent values (§5.4), on the Until side as on
the From side, and the windows of the lookahead test."""
from __future__ import annotations

import pytest
from test_formula import NOW, P, fact, promise

from promisecheck.model.errors import InputError
from promisecheck.model.formula import (
    CxTracker,
    Promised,
    check_predicates,
    formulable,
    free_variables,
    ground,
    parse_formula,
)


def _track(formula: str, steps: list[tuple[tuple[str, ...], tuple[str, ...]]]) -> list[Promised]:
    """The CX tracker's values after each (facts true, active promises) update."""
    tracker = CxTracker(ground(parse_formula(formula), {}))
    return [tracker.update(frozenset(map(fact, fs)), [promise(p) for p in ps], NOW)
            for fs, ps in steps]


def test_until_tie_keeps_the_stored_promise() -> None:
    """§5.2 for negated promises: an equal time offered first does not replace the stored one;
    (not (p)) shows p's Until as its From."""
    got = _track("(not (p))", [(("p",), ("p -1015 G1",)), (("p",), ("p -1015 G2", "p -1015 G1"))])
    assert got == [P(False, 1015, "G1", None, ""), P(False, 1015, "G1", None, "")], got


def test_until_strictly_earlier_promise_replaces_the_stored_one() -> None:
    got = _track("(not (p))", [(("p",), ("p -1015 G1",)), (("p",), ("p -1014 G2", "p -1015 G1"))])
    assert got[-1] == P(False, 1014, "G2", None, ""), got


def test_until_falls_back_when_the_stored_time_goes() -> None:
    got = _track("(not (p))", [(("p",), ("p -1015 G1", "p -1016 G2")), (("p",), ("p -1016 G2",))])
    assert got[-1] == P(False, 1016, "G2", None, ""), got


def test_from_tie_keeps_the_stored_promise() -> None:
    got = _track("(not (not (p)))", [((), ("p +1010 G1",)), ((), ("p +1010 G2", "p +1010 G1"))])
    assert got[-1] == P(False, 1010, "G1", None, ""), got


def test_conjunction_until_set_again_when_the_time_changes() -> None:
    """The set rule fires when the candidate's time differs from the stored one."""
    steps = [(("r1", "r2"), ("r1 -1015 G1", "r2 -1020 G2")),
             (("r1", "r2"), ("r1 -1012 G3", "r1 -1015 G1", "r2 -1020 G2"))]
    got = _track("(and (r1) (r2))", steps)
    assert got == [P(True, None, "", 1015, "G1"), P(True, None, "", 1012, "G3")], got


def test_conjunction_until_cleared_when_it_becomes_unsatisfied() -> None:
    """§5.4: U clears when no satisfied child carries a U; the stale U stays otherwise."""
    steps = [(("r1", "r2"), ("r1 -1015 G1", "r2 -1020 G2")), (("r2",), ("r2 -1020 G2",))]
    got = _track("(and (r1) (r2))", steps)
    assert got[-1] == P(False, None, "", None, ""), got
    steps = [(("r1", "r2"), ("r1 -1015 G1", "r2 -1020 G2")), (("r2",), ("r1 -1015 G1", "r2 -1020 G2"))]
    got = _track("(and (r1) (r2))", steps)
    assert got[-1] == P(False, None, "", 1015, "G1"), got
    steps = [(("r1", "r2"), ("r1 -1015 G1", "r2 -1020 G2")), ((), ())]
    got = _track("(and (r1) (r2))", steps)
    assert got[-1] == P(False, None, "", None, ""), got


def test_disjunction_until_is_the_latest_satisfied_child() -> None:
    steps = [(("g1", "g2"), ("g1 -1020 G1", "g2 -1015 G2"))]
    got = _track("(or (g1) (g2))", steps)
    assert got == [P(True, None, "", 1020, "")], got


def test_disjunction_until_cleared_when_a_satisfied_child_has_none() -> None:
    steps = [(("g1", "g2"), ("g1 -1020 G1", "g2 -1015 G2")), (("g1", "g2"), ("g1 -1020 G1",))]
    got = _track("(or (g1) (g2))", steps)
    assert got[-1] == P(True, None, "", None, ""), got


def test_disjunction_until_cleared_when_unsatisfied() -> None:
    steps = [(("g1", "g2"), ("g1 -1020 G1", "g2 -1015 G2")), ((), ("g1 -1020 G1", "g2 -1015 G2"))]
    got = _track("(or (g1) (g2))", steps)
    assert got[-1] == P(False, None, "", None, ""), got


@pytest.mark.parametrize("semantics,from_,lt,want", [
    ("cx", NOW - 1, 30, False), ("cx", NOW, 30, True), ("cx", NOW + 29, 30, True),
    ("cx", NOW + 30, 30, False), ("paper", NOW + 30, 30, True), ("paper", NOW + 31, 30, False),
    ("paper", NOW - 5, 0, True)])
def test_lookahead_window_edges(semantics: str, from_: int, lt: int, want: bool) -> None:
    got = formulable(Promised(False, from_, None), NOW, lt, semantics)
    assert got == want, (semantics, from_, lt, got)


def test_unknown_semantics_is_refused() -> None:
    with pytest.raises(ValueError, match="unknown semantics"):
        formulable(Promised(True, None, None), NOW, 1, "cx2")  # type: ignore[arg-type]


# --- error positions: line and column told apart ----------------------------------------------

def _error(call, *args, **kwargs) -> InputError:
    with pytest.raises(InputError) as caught:
        call(*args, **kwargs)
    return caught.value


@pytest.mark.parametrize("text,signatures,fragment", [
    ("(and (q)\n   (r A))", {"q": 0}, "unknown predicate 'r'; expected one of: q"),
    ("(and (q)\n   (q A))", {"q": 0}, "predicate q takes 0 arguments, got 1"),
])
def test_predicate_errors_name_line_then_column(text: str, signatures: dict, fragment: str) -> None:
    err = _error(check_predicates, parse_formula(text, source="d.pddl"), signatures, source="d.pddl")
    got = (err.line, err.column, str(err))
    assert got == (2, 4, f"d.pddl:2:4: {fragment}"), got


def test_grounding_errors_name_line_then_column() -> None:
    err = _error(ground, parse_formula("(and (q)\n     (p ?x))", source="g.pddl"), {},
                 source="g.pddl")
    got = (err.line, err.column, str(err).split(": ")[0])
    assert got == (2, 6, "g.pddl:2:6"), got
    err = _error(ground, parse_formula("(and (q)\n  (exists (?x - robt) (p ?x)))"), {"t": []})
    assert (err.line, err.column) == (2, 3), str(err)
    assert "unknown type 'robt'; expected one of: object, t" in str(err), str(err)


@pytest.mark.parametrize("line,column,want", [
    (None, None, "f.clp: bad"), (3, None, "f.clp:3: bad"), (3, 7, "f.clp:3:7: bad")])
def test_input_error_places(line, column, want: str) -> None:
    got = str(InputError("bad", source="f.clp", line=line, column=column))
    assert got == want, got


def test_objects_must_be_lists() -> None:
    err = _error(ground, parse_formula("(q)"), {"robot": "R1"}, source="o.json")
    assert str(err) == ("o.json: objects of type 'robot': expected a list of names, got a string"), err


# --- parsing corners ------------------------------------------------------------------------

@pytest.mark.parametrize("text,fragment", [
    ("(< A B)", "unknown connective '<'"),
    ("(0p A)", "unknown connective '0p'"),
    (")", "expected '(' to start a formula, got ')' (unbalanced parentheses)"),
    ("(and &x)", "got '&x' (write (&x) for a predicate without arguments)"),
    ("(and (p) ()", "expected and, or, not, imply, exists, forall, = or a predicate name after '('"),
])
def test_parse_corner_errors(text: str, fragment: str) -> None:
    err = _error(parse_formula, text)
    assert fragment in str(err), (fragment, str(err))


def test_free_variables_of_an_implication_are_both_sides() -> None:
    got = free_variables(parse_formula("(imply (p ?x) (q ?y))"))
    assert got == {"?x", "?y"}, got
