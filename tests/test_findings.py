"""Xenonite findings: each trace reproduces, replays on the executive, and the encoding's form
of the violated claim agrees on the violating step (and on the step before it)."""
from __future__ import annotations

import pytest
import z3

from promisecheck.encodings.layout import encode_state, state_equals
from promisecheck.encodings.transition import Encoding
from promisecheck.proofs.trace import replay
from promisecheck.properties.claims import claims_of
from promisecheck.scenarios.findings import FINDINGS, finding

_ENC: dict[tuple, Encoding] = {}


def _enc(f) -> Encoding:
    key = (f.configuration, f.robots, f.containers, f.may_stall, f.pending_timeout)
    if key not in _ENC:
        _ENC[key] = Encoding(f.scenario())
    return _ENC[key]


def _encoding_says_violated(enc: Encoding, prop: str, states, steps, i: int) -> bool:
    """Is the symbolic claim true at step i (states i, i+1) of this concrete trace?"""
    solver = z3.SolverFor("QF_BV")
    solver.add(state_equals(enc.sv(i), encode_state(enc.lay, states[i])),
               state_equals(enc.sv(i + 1), encode_state(enc.lay, states[i + 1])),
               enc.step_equals(i, steps[i]))
    bads = [c.at(enc, i) if c.kind == "step" else c.at(enc, i + 1) for c in claims_of(prop)]
    solver.add(z3.Or(bads))
    return solver.check() == z3.sat


@pytest.mark.parametrize("name", [f.name for f in FINDINGS])
def test_finding_reproduces_and_the_encoding_agrees(name: str) -> None:
    f = finding(name)
    enc = _enc(f)
    found = f.trace(enc.scn)
    assert found is not None, (name, "the finding no longer reproduces")
    rep = replay(enc.scn, found.steps)
    assert rep.states == found.states, (name, rep.mismatch)
    last = len(found.steps) - 1
    assert _encoding_says_violated(enc, f.property, found.states, found.steps, last), (name, found.message)
    assert not _encoding_says_violated(enc, f.property, found.states, found.steps, last - 1), name


@pytest.mark.parametrize("name", [f.name for f in FINDINGS if f.property == "promises_kept"])
def test_scoped_promise_claims_agree_on_a_finding(name: str) -> None:
    """On the violating step of a broken-promise finding, every promises_kept[C:i] of the
    scenario: the encoding's form fires exactly where the concrete one does, and at least one
    (the broken promise's class) fires.  Xenonite's current-promise records stand for several
    classes at once (DELIVER-MACHINE1 and -2 promise the same start location), so this is where
    a record's in-scope members matter."""
    f = finding(name)
    enc = _enc(f)
    found = f.trace(enc.scn)
    assert found is not None, name
    last = len(found.steps) - 1
    s, st, s2 = found.states[last], found.steps[last], found.states[last + 1]
    names = sorted({f"promises_kept[{sl.cls}:{k}]" for sl in enc.scn.slots for k in range(len(sl.promises))})
    fired = [n for n in names if claims_of(n)[0].concrete(enc.scn, s, st, s2)]
    assert fired, (name, "no scoped claim sees the broken promise")
    for n in names:
        assert _encoding_says_violated(enc, n, found.states, found.steps, last) == (n in fired), (name, n)


def test_unknown_finding_is_an_input_error() -> None:
    from promisecheck.model.errors import InputError
    with pytest.raises(InputError, match="expected one of"):
        finding("no-such-finding")
