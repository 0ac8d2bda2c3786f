"""Promise claims scoped to one goal class and promise: promises_kept[C:i], promises_kept[C],
promises_achieved[C:i] (properties/claims.py:claims_of).

On the catalogue's promise entries, every step of the breadth-first graph: the whole claim is
violated exactly when one of its scoped claims is.  BMC's scoped verdicts match the
breadth-first oracle, and a scoped claim holds where only another class breaks its promise
(the planted case that shows scoping is not a renaming).  Bad names are one-line errors.
"""
from __future__ import annotations

import json

import pytest
from test_random_scenarios import first_violations, scoped_names

from promisecheck import cli
from promisecheck.model.executive import initial_state, successors
from promisecheck.proofs.bmc import bmc
from promisecheck.proofs.verdict import HOLDS_TO_DEPTH, VIOLATED
from promisecheck.properties.claims import CLAIMS, claims_of, is_property, scope_of
from promisecheck.scenarios.catalogue import NAMES, entry

PROMISE_ENTRIES = ("promise-late", "promise-of-the-present", "scenario2", "bug-promise-kept-on-failure")


def _edges(scn, depth: int):
    s0 = initial_state(scn)
    seen, level = {s0}, [s0]
    for _ in range(depth):
        nxt = []
        for s in level:
            for st, s2 in successors(scn, s):
                yield s, st, s2
                if s2 not in seen:
                    seen.add(s2)
                    nxt.append(s2)
        level = nxt


@pytest.mark.parametrize("name", PROMISE_ENTRIES)
def test_scoped_claims_partition_the_whole_claim_on_every_edge(name: str) -> None:
    scn = entry(name).scenario()
    names = scoped_names(scn)
    hits = 0
    for s, st, s2 in _edges(scn, 14):
        for base in ("promises_kept", "promises_achieved"):
            whole = bool(CLAIMS[base][0].concrete(scn, s, st, s2))
            parts = [bool(claims_of(n)[0].concrete(scn, s, st, s2))
                     for n in names if n.startswith(base + "[") and ":" in n]
            assert whole == any(parts), (name, base, st)
            hits += whole
    if name in ("promise-late", "promise-of-the-present"):
        assert hits > 0, (name, "no promise violation within depth 14: the check saw nothing")


@pytest.mark.parametrize("name", ["promise-late", "promise-of-the-present"])
def test_scoped_bmc_matches_the_breadth_first_oracle(name: str) -> None:
    scn = entry(name).scenario()
    names = scoped_names(scn)
    verdicts = bmc(scn, names, 14)
    got = {p: v.depth if v.status == VIOLATED else None if v.status == HOLDS_TO_DEPTH
           else v.describe() for p, v in verdicts.items()}
    assert got == first_violations(scn, 14, names)
    assert any(d is not None for d in got.values()) and any(d is None for d in got.values()), got


def test_a_class_whose_promises_hold_is_not_blamed_for_another_s() -> None:
    """promise-late: START-MACHINE's READY promise comes too early (violated at 13, like the
    whole claim); CLEAN-MACHINE's IDLE promise is not broken on those paths."""
    scn = entry("promise-late").scenario()
    v = bmc(scn, ("promises_kept", "promises_kept[START-MACHINE:0]", "promises_kept[CLEAN-MACHINE]"), 14)
    assert v["promises_kept"].status == VIOLATED and v["promises_kept"].depth == 13
    assert v["promises_kept[START-MACHINE:0]"].status == VIOLATED
    assert v["promises_kept[START-MACHINE:0]"].depth == 13
    assert v["promises_kept[CLEAN-MACHINE]"].status == HOLDS_TO_DEPTH


def test_names() -> None:
    assert scope_of("promises_kept[DELIVER:1]") == ("promises_kept", "DELIVER", 1)
    assert scope_of("promises_achieved[START-MACHINE]") == ("promises_achieved", "START-MACHINE", None)
    for bad in ("promises_kept[]", "promises_kept[A:]", "deadlock_freedom[A]", "promises_kept[A:1]x",
                "promises_kept[A B]", "promises_kept[A:-1]"):
        assert scope_of(bad) is None and not is_property(bad), bad
    with pytest.raises(KeyError):
        claims_of("deadlock_freedom[A]")
    assert all(is_property(n) for n in CLAIMS)


def _cli(capsys, *argv: str) -> tuple[int, str, str]:
    """(exit code, stdout, stderr without the engines' progress lines), in-process."""
    code = cli.main(list(argv))
    out, err = capsys.readouterr()
    return code, out, "\n".join(ln for ln in err.splitlines() if not ln.startswith("depth "))


@pytest.mark.parametrize("prop, says", [
    ("promises_kept[FOO:0]", "no goal of class or family 'FOO' in promise-late; expected one of "
                             "promises_kept[START-MACHINE:0], promises_kept[CLEAN-MACHINE:0]"),
    ("promises_kept[START-MACHINE:3]", "START-MACHINE has 1 promise(s), numbered from 0"),
    ("promises_kept[START-MACHINE", "unknown property 'promises_kept[START-MACHINE'"),
])
def test_a_bad_scoped_name_is_a_one_line_error(capsys, prop: str, says: str) -> None:
    for argv in (["check", "promise-late", "--engine", "bmc", "--depth", "3", "--property", prop],
                 ["sweep", "promise-late", "--param", "pending_timeout=1..2", "--depth", "3",
                  "--property", prop]):
        code, out, err = _cli(capsys, *argv)
        assert code == 3, (argv, out, err)
        assert says in err and "Traceback" not in err, err
        assert len(err.strip().splitlines()) == 1, err


def test_a_scoped_counterexample_is_written_and_replays(capsys, tmp_path) -> None:
    trace = tmp_path / "t.itf.json"
    _, out, _ = _cli(capsys, "check", "promise-late", "--engine", "bmc", "--depth", "14", "--json",
                     "--trace", str(trace), "--property", "promises_kept[START-MACHINE:0]",
                     "--property", "promises_kept[CLEAN-MACHINE]")
    rows = [json.loads(line) for line in out.splitlines() if line.startswith("{")]
    assert {x["property"]: x["verdict"] for x in rows} == {
        "promises_kept[START-MACHINE:0]": "violated",
        "promises_kept[CLEAN-MACHINE]": "no counterexample up to depth"}, out
    code, out, err = _cli(capsys, "replay", str(trace))
    assert "the violation is re-derived" in out, (code, out, err)
    assert "VIOLATED: promises_kept[START-MACHINE:0]:" in out


def test_every_catalogue_entry_accepts_its_scoped_names() -> None:
    """Every (class, promise) of every entry is a valid scoped name there (no false refusals)."""
    from promisecheck.properties.claims import scope_error
    for name in NAMES:
        scn = entry(name).scenario()
        for n in scoped_names(scn):
            assert scope_error(n, scn) is None, (name, n)
