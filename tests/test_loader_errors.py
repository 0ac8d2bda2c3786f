# ruff: noqa: E501  (the pinned messages are long on purpose: they are exact)
"""Bad scenario files: each gives one line `FILE:LINE:COL: what was expected`, exit 3, and
leaves every file as it was.  Each case edits one line of the starter scenario (`promisecheck
new`) or of its domain and pins the exact message."""
from __future__ import annotations

import os
from pathlib import Path

import pytest

from promisecheck.cli.main import main
from promisecheck.cli.scenario_files import starter_text

S, D = "mine.cx", "mine-domain.pddl"

# (id, file, line, old text, new text, expected message after "FILE:")
CASES = [
    ('unknown-predicate', S, 13, '(robot-at ?r SHELF)', '(robot-on ?r SHELF)',
     "13:25: unknown predicate 'robot-on' in goal class BRING-PART; the domain declares: robot-at, part-at, holding, hand-free"),
    ('unknown-object', S, 13, '(part-at ?x SHELF)', '(part-at ?x ATTIC)',
     "13:56: unknown object 'ATTIC' in goal class BRING-PART"),
    ('wrong-arity', S, 13, '(part-at ?x SHELF)', '(part-at ?x)',
     '13:44: wrong arity in goal class BRING-PART: part-at takes 2 argument(s) (part place), got 1'),
    ('type-mismatch', S, 13, '(robot-at ?r SHELF)', '(robot-at ?x SHELF)',
     '13:34: type mismatch in goal class BRING-PART: ?x is a part, expected a robot'),
    ('type-mismatch-object', S, 8, '(robot-at R1 SHELF)', '(robot-at P1 SHELF)',
     '8:20: type mismatch in facts: P1 is a part, expected a robot'),
    ('negative-duration', S, 10, '(duration 4 6)', '(duration -1 6)',
     '10:16: expected duration bounds 0 <= MIN <= MAX, got -1 6'),
    ('duration-min-above-max', S, 10, '(duration 4 6)', '(duration 7 6)',
     '10:16: expected duration bounds 0 <= MIN <= MAX, got 7 6'),
    ('non-integer-duration', S, 10, '(duration 4 6)', '(duration 4 6.5)',
     "10:28: expected a maximum duration (a whole number), got '6.5'"),
    ('negative-lookahead', S, 15, '(lookahead 0)', '(lookahead -5)',
     '15:16: expected a lookahead in seconds >= 0, got -5'),
    ('non-integer-lookahead', S, 15, '(lookahead 0)', '(lookahead 2.5)',
     "15:16: expected a lookahead in seconds (a whole number), got '2.5'"),
    ('non-integer-offset', S, 17, '(offset 12)', '(offset 1.5)',
     "17:43: non-integer offset '1.5': expected whole seconds after the goal's dispatch"),
    ('negative-offset', S, 17, '(offset 12)', '(offset -2)',
     '17:43: expected an offset >= 0, got -2'),
    ('undeclared-resource', S, 7, '(resources part)', '(resources place)',
     '16:16: undeclared resource ?x in goal class BRING-PART: add its type or the object to the (resources ...) clause'),
    ('plan-action-not-in-domain', S, 18, '(pick ?r ?x SHELF)', '(grab ?r ?x SHELF)',
     "18:12: plan action 'grab' is not in the domain; it declares: move, pick, drop"),
    ('plan-wrong-arity', S, 18, '(pick ?r ?x SHELF)', '(pick ?r ?x)',
     '18:11: wrong arity: action pick takes 3 argument(s), got 2'),
    ('plan-type-mismatch', S, 18, '(pick ?r ?x SHELF)', '(pick ?r ?x P1)',
     '18:23: type mismatch in goal class BRING-PART plan: P1 is a part, expected a place'),
    ('unbalanced-open', S, 13, '(hand-free ?r)))', '(hand-free ?r))',
     "3:1: unbalanced '(': the list opened at 3:1 is never closed"),
    ('unbalanced-close', S, 14, '(part-at ?x MACHINE))', '(part-at ?x MACHINE)))',
     "20:33: unbalanced ')': no '(' is open here"),
    ('duplicate-agent', S, 9, '(agent R1 (robot R1) (local (hand-free R1)))', '(agent R1 (robot R1) (local (hand-free R1))) (agent R1 (robot R1))',
     "9:55: duplicate agent 'R1' (first at line 9)"),
    ('duplicate-object', S, 5, '(part P1)', '(part P1 R1)',
     "5:54: duplicate object 'R1'"),
    ('duplicate-clause-in-goal', S, 15, '(lookahead 0)', '(lookahead 0) (lookahead 1)',
     "15:19: duplicate clause 'lookahead' in goal class BRING-PART"),
    ('duplicate-top-clause', S, 19, '(end (part-at P1 MACHINE))', '(end (part-at P1 MACHINE)) (end (part-at P1 SHELF))',
     "19:30: duplicate clause 'end' (first at line 19)"),
    ('unknown-variable', S, 14, '(part-at ?x MACHINE)', '(part-at ?y MACHINE)',
     '14:25: unknown variable ?y in goal class BRING-PART; in scope: ?r, ?x'),
    ('unknown-type', S, 12, '?x - part', '?x - widget',
     "12:28: unknown type 'widget' for ?x in goal class BRING-PART"),
    ('unknown-action', S, 10, '(action move', '(action fly',
     "10:11: unknown action 'fly'; the domain declares: move, pick, drop"),
    ('unknown-clause', S, 19, '(end (part-at P1 MACHINE))', '(finish (part-at P1 MACHINE))',
     '19:3: expected a clause (domain, problem, parameter, let, objects, local-predicates, resources, planner-prune, facts, agent, action, structure, goal-class, end, options, horizon, catalogue, extends, set), got (finish ...)'),
    ('catalogue-unknown-property', S, 19, '(end (part-at P1 MACHINE))', '(end (part-at P1 MACHINE)) (catalogue (planted wait_end))',
     "19:50: unknown property 'wait_end'; expected one of deadlock_freedom, promise_graph_acyclic, timeout_soundness, resources_held_exclusively, lifecycle_legal, promises_kept, promises_achieved, goals_finish, waits_end, no_livelock"),
    ('catalogue-liveness-verdict', S, 19, '(end (part-at P1 MACHINE))', '(end (part-at P1 MACHINE)) (catalogue (expect (waits_end sometimes)))',
     '19:49: expected (PROPERTY holds|violated)'),
    ('missing-domain-file', S, 4, '"mine-domain.pddl"', '"nowhere.pddl"',
     '4:11: expected an existing file, nowhere.pddl does not exist'),
    ('unknown-local-predicate', S, 6, 'holding hand-free', 'holding hands-free',
     "6:29: unknown predicate 'hands-free' in local-predicates; the domain declares: robot-at, part-at, holding, hand-free"),
    ('negative-pending-timeout', S, 20, '(pending-timeout 30)', '(pending-timeout -3)',
     '20:29: expected a pending timeout in seconds >= 0, got -3'),
    ('negative-latency', S, 20, '(pending-timeout 30)', '(latency -2)',
     '20:21: expected a latency in seconds >= 0, got -2'),
    ('unknown-semantics', S, 20, '(pending-timeout 30)', '(semantics fancy)',
     '20:12: expected (semantics cx|paper), (replicate-promises yes|no), (promise-resources yes|no), (til-planning yes|no), (locks per-mutex|atomic), (promise-expiry by-promiser|global), (pending-timeout S|none), (latency S) or (planted-bug NAME...)'),
    ('promise-without-offset', S, 17, ' (offset 12)', '',
     '17:5: expected (offset N) in the promise of goal class BRING-PART'),
    ('no-precondition', S, 13, '(precondition (and (robot-at ?r SHELF) (part-at ?x SHELF) (hand-free ?r)))', '',
     '11:3: expected a (precondition FORMULA) clause'),
    ('no-plan', S, 18, '(plan (pick ?r ?x SHELF) (move ?r SHELF MACHINE) (drop ?r ?x MACHINE))', '',
     '11:3: expected (plan ...) entries or (expand-with-planner) in goal class BRING-PART'),
    ('negative-fact', S, 8, '(part-at P1 SHELF)', '(not (part-at P1 SHELF))',
     '8:30: expected a positive fact: the initial state lists what holds'),
    ('timer-non-integer-delay', S, 10, '(duration 4 6)', '(duration 4 6) (timer 1.5 (robot-at ?r ?to))',
     "10:38: expected a delay in seconds (a whole number), got '1.5'"),
    ('unterminated-string', S, 4, '"mine-domain.pddl"', '"mine-domain.pddl',
     '4:11: unterminated string: expected \'"\' before the end of the line'),
    ('unknown-parameter', S, 15, '(lookahead 0)', '(lookahead $wait)',
     "15:16: unknown parameter or list 'wait'; declared: none"),
    ('not-a-formula', S, 14, '(objective (part-at ?x MACHINE))', '(objective part-at)',
     '14:5: expected (objective FORMULA), one formula in parentheses'),
    ('domain-unknown-predicate', D, 18, '(at start (part-at ?x ?p))', '(at start (part-on ?x ?p))',
     "18:60: unknown predicate 'part-on' in action pick; the domain declares: robot-at, part-at, holding, hand-free"),
    ('domain-duplicate-predicate', D, 9, '(hand-free ?r - robot))', '(hand-free ?r - robot) (holding ?r - robot))',
     "9:29: duplicate predicate 'holding' (first declared at line 8)"),
    ('domain-negative-duration', D, 12, '(= ?duration 5)', '(= ?duration -5)',
     '12:28: expected a duration >= 0, got -5'),
    ('domain-type-mismatch', D, 27, '(at end (part-at ?x ?p))', '(at end (part-at ?p ?x))',
     '27:35: type mismatch in action drop: ?p is a place, expected a part'),
    ('domain-bad-qualifier', D, 13, '(at start (robot-at ?r ?from))', '(sometime (robot-at ?r ?from))',
     '13:21: expected (at start F), (over all F) or (at end F)'),
    ('domain-parameters-not-a-list', D, 11, '(?r - robot ?from - place ?to - place)', '?r',
     '11:17: expected (?x - type ...)'),  # found by the fuzz: was a TypeError
    ('domain-up-rejects-two-cases', D, 9, '(hand-free ?r - robot))', '(hand-free ?r - robot) (Hand-Free ?r - robot))',
     "9:29: unified-planning's PDDL reader rejects this: Name hand-free already defined!"),  # ours reads two predicates, UP one name
]


def _write(tmp: Path) -> None:
    scenario, domain = starter_text(D)
    (tmp / S).write_text(scenario, encoding="utf-8")
    (tmp / D).write_text(domain, encoding="utf-8")


def _edit(path: Path, line: int, old: str, new: str) -> None:
    lines = path.read_text(encoding="utf-8").split("\n")
    assert old in lines[line - 1], (line, old, lines[line - 1])
    lines[line - 1] = lines[line - 1].replace(old, new, 1)
    path.write_text("\n".join(lines), encoding="utf-8")


def _snapshot(tmp: Path) -> dict[str, tuple[bytes, int]]:
    return {p.name: (p.read_bytes(), p.stat().st_mtime_ns) for p in sorted(tmp.iterdir())}


def run_check(tmp: Path, capsys) -> tuple[int, str]:
    old = os.getcwd()
    os.chdir(tmp)
    try:
        code = main(["check", "--engine", "bmc", S, "--depth", "1"])
    finally:
        os.chdir(old)
    return code, capsys.readouterr().err


@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_bad_input_names_file_line_column(case, tmp_path, capsys):
    name, file, line, old, new, want = case
    _write(tmp_path)
    _edit(tmp_path / file, line, old, new)
    before = _snapshot(tmp_path)
    code, err = run_check(tmp_path, capsys)
    assert code == 3, (code, err)
    assert err.count("\n") == 1 and "Traceback" not in err, err
    if want is not None:
        assert err == f"promisecheck: error: {file}:{want}\n", err
    assert _snapshot(tmp_path) == before, "a file changed"


def test_the_starter_itself_is_accepted(tmp_path, capsys):
    """The unedited starter passes check (bmc, depth 1), so every case above fails by its edit."""
    _write(tmp_path)
    code, err = run_check(tmp_path, capsys)
    assert code == 0, err


def test_non_utf8_bytes_are_located(tmp_path, capsys):
    _write(tmp_path)
    raw = (tmp_path / S).read_bytes().replace(b"SHELF MACHINE", b"SHELF MACH\xffINE", 1)
    (tmp_path / S).write_bytes(raw)
    code, err = run_check(tmp_path, capsys)
    assert (code, err) == (3, "promisecheck: error: mine.cx:5:40: expected UTF-8 text, got "
                              "byte 0xff\n"), (code, err)


def test_empty_file(tmp_path, capsys):
    _write(tmp_path)
    (tmp_path / S).write_text("; nothing\n")
    code, err = run_check(tmp_path, capsys)
    assert (code, err) == (3, "promisecheck: error: mine.cx:1:1: expected (scenario NAME ...), "
                              "the file is empty\n"), (code, err)
