"""Fuzz tier of the command line (issue 10, "Keep it true"): random argument vectors and
mutated formula requests, run in-process.  Every run must end with one of the exit codes the
README documents for its command, print no traceback and create no folder; on small catalogue
scenarios the bmc and bfs engines must give the same verdict per property.

The default profile is sized to run in about a minute; the `slow` tests run the same
properties with more examples, more scenarios and deeper checks (`pytest -m slow`).
"""
from __future__ import annotations

import contextlib
import importlib
import io
import json
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from promisecheck.proofs.bmc import SOLVERS
from promisecheck.properties.claims import PROPERTIES
from promisecheck.scenarios.findings import FINDINGS

cli = importlib.import_module("promisecheck.cli.main")

EXIT_CODES = {   # README.md, "Exit codes" (2 is also an interrupt or a closed pipe: not fuzzed)
    "check": {0, 1, 2, 3}, "simulate": {0, 2, 3}, "formula": {0, 3}, "pddl": {0, 3},
    "catalogue": {0, 3}, "finding": {1, 2, 3},
}
SMALL = ("scenario1", "bug-take-delayed-resource")
BAD_NAMES = ("no-such-scenario", "", "SCENARIO1", "-", "scenario1 ")
ODD = ("-1", "0", "-0", "nan", "inf", "-inf", "", "x", "1e3", "0x10", " 3", "9" * 30,
       "9" * 5000, "\u0663")   # the last is an Arabic-Indic digit 3, which int() accepts
SECONDS = ("0.5", "2", "1e-3", "nan", "inf", "-1", "0", "", "x", "1e309")
QUICK = settings(deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                       HealthCheck.data_too_large])


@dataclass(frozen=True)
class Outcome:
    code: int
    out: str
    err: str


def run_main(argv: list[str], cwd: Path, stdin: bytes = b"") -> Outcome:
    """The command line in-process in folder cwd, its output captured; standard input is
    `stdin`."""
    out, err = io.StringIO(), io.StringIO()
    saved = sys.stdin
    sys.stdin = io.TextIOWrapper(io.BytesIO(stdin), encoding="utf-8")
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err), \
                contextlib.chdir(cwd):
            code = cli.main(argv)
    finally:
        sys.stdin = saved
    return Outcome(code, out.getvalue(), err.getvalue())


@pytest.fixture(scope="module")
def workdir(tmp_path_factory) -> Path:
    """A folder with the kinds of paths the fuzzer writes to: free names, a regular file (to
    put a path through), a folder, a file that is not a trace."""
    root = tmp_path_factory.mktemp("fuzz")
    (root / "regular").write_text("not a folder")
    (root / "notes.json").write_text('{"mine": true}')
    (root / "folder").mkdir()
    return root


def output_paths(root: Path, suffix: str) -> st.SearchStrategy[str]:
    return st.sampled_from([
        str(root / f"out{suffix}"), str(root / "folder"), str(root / "regular" / f"t{suffix}"),
        str(root / "missing" / f"t{suffix}"), str(root / "notes.json"), f"/proc/t{suffix}",
        f"/proc/no-such-dir/t{suffix}", "", str(root / "out.txt")])


def _flags(draw, options: dict[str, st.SearchStrategy[str] | None]) -> list[str]:
    """A random selection of options (None: a switch), each with a drawn value."""
    chosen = draw(st.lists(st.sampled_from(sorted(options)), max_size=4, unique=True))
    argv: list[str] = []
    for name in chosen:
        argv.append(name)
        if options[name] is not None:
            argv.append(draw(options[name]))
    return argv


def _scenario_options() -> dict[str, st.SearchStrategy[str] | None]:
    return {"--robots": st.sampled_from(("1", "2") + ODD[:8]),
            "--containers": st.sampled_from(("1", "2") + ODD[:8]),
            "--configuration": st.sampled_from(("apr2022", "dec2021", "jan2020")),
            "--semantics": st.sampled_from(("cx", "paper", "bogus"))}


@st.composite
def check_argv(draw, root: Path, scenarios: tuple[str, ...] = SMALL) -> list[str]:
    """`check` on a small scenario, always with a small (<= 8, so that planted bugs are found)
    or an odd depth (a valid depth beyond the small ones would make bmc run for minutes)."""
    scenario = draw(st.sampled_from(scenarios + BAD_NAMES))
    depth = draw(st.one_of(st.integers(0, 8).map(str), st.sampled_from(ODD)))
    try:
        if int(depth) > 8:
            depth = "-1"
    except ValueError:
        pass
    options = {**_scenario_options(),
               "--engine": st.sampled_from(("bmc", "bfs", "BMC", "")),
               "--budget": st.sampled_from(SECONDS),
               "--property": st.sampled_from(PROPERTIES + ("no_such_property", "")),
               "--pending-timeout": st.sampled_from(("0", "5", "60") + ODD),
               "--no-timeouts": None,
               "--solver": st.sampled_from(SOLVERS + ("z3",)),
               "--max-states": st.sampled_from(("1", "50", "100000") + ODD),
               "--trace": output_paths(root, ".itf.json"),
               "--timeline": output_paths(root, ".png")}
    # bmc unless a drawn --engine overrides it (the default, auto, waits for its prover)
    return ["check", scenario, "--engine", "bmc", "--depth", depth, *_flags(draw, options)]


@st.composite
def simulate_argv(draw, root: Path, scenarios: tuple[str, ...] = SMALL) -> list[str]:
    scenario = draw(st.sampled_from(scenarios + BAD_NAMES))
    options = {**_scenario_options(),
               "--seed": st.sampled_from(("0", "7", "-3", "x", "9" * 40)),
               "--scheduler": st.sampled_from(("effects-first", "random", "fifo")),
               "--planner-timeout": st.sampled_from(SECONDS),
               "--max-steps": st.sampled_from(("1", "10", "1000") + ODD),
               "--budget": st.sampled_from(SECONDS),
               "--timeline": output_paths(root, ".png"),
               "--json": None}
    return ["simulate", scenario, *_flags(draw, options)]


@st.composite
def pddl_argv(draw, root: Path) -> list[str]:
    scenario = draw(st.sampled_from(SMALL + BAD_NAMES))
    agent = draw(st.sampled_from(("WALL-E", "WALL-E", "R2D2", "EVE", "")))
    goal = draw(st.sampled_from(("CLEAN-MACHINE(C1)", "CLEAN-MACHINE(C1)", "CLEAN-MACHINE(C2)",
                                 "START-MACHINE", "")))
    options = {**_scenario_options(),
               "--at": st.sampled_from(("0", "5", "100000") + ODD),
               "--seed": st.sampled_from(("0", "-3", "x")),
               "--out": st.sampled_from((str(root / "pddl"), str(root / "regular"),
                                         str(root / "missing" / "p"), "/proc/no-such-dir/p",
                                         str(root / "folder"), "")),
               "--force": None}
    return ["pddl", scenario, "--agent", agent, "--goal", goal, *_flags(draw, options)]


@st.composite
def finding_argv(draw, root: Path) -> list[str]:
    name = draw(st.sampled_from(tuple(f.name for f in FINDINGS[:2]) + BAD_NAMES))
    options = {"--tail": st.sampled_from(("0", "3", "30") + ODD),
               "--trace": output_paths(root, ".itf.json"),
               "--timeline": output_paths(root, ".png")}
    return ["finding", name, *_flags(draw, options)]


def any_argv(root: Path) -> st.SearchStrategy[list[str]]:
    """An argument vector of any command, or of none."""
    junk = st.lists(st.sampled_from(("--depth", "3", "scenario1", "--", "-h", "x", "")),
                    max_size=3)
    return st.one_of(
        check_argv(root), simulate_argv(root), pddl_argv(root), finding_argv(root),
        st.tuples(st.just("catalogue"), junk).map(lambda t: [t[0], *t[1]]),
        st.tuples(st.sampled_from(("frobnicate", "", "CHECK")), junk).map(lambda t: [t[0], *t[1]]),
        junk)


def assert_documented(argv: list[str], got: Outcome, root: Path) -> None:
    """The outcome keeps the documented promises of the command line."""
    command = argv[0] if argv and argv[0] in EXIT_CODES else None
    allowed = EXIT_CODES.get(command, {3}) if argv else {3}
    if "-h" in argv or "--help" in argv:
        allowed = allowed | {0}
    assert got.code in allowed, (argv, got.code, got.err[-400:])
    assert "Traceback" not in got.err, (argv, got.err[-1000:])
    assert not (root / "missing").exists(), (argv, "a folder was created for an output path")
    assert (root / "notes.json").read_text() == '{"mine": true}', (argv, "a file was replaced")
    if got.code == 3:
        lines = [ln for ln in got.err.splitlines() if not ln.startswith("depth ")]
        assert len(lines) == 1 and lines[0].startswith("promisecheck: error: "), (argv, got.err)


def _argv_case(root: Path, argv: list[str]) -> None:
    assert_documented(argv, run_main(argv, root), root)


@settings(QUICK, max_examples=400)
@given(data=st.data())
def test_fuzz_argv(workdir: Path, data) -> None:
    _argv_case(workdir, data.draw(any_argv(workdir)))


@pytest.mark.slow
@settings(QUICK, max_examples=1500)
@given(data=st.data())
def test_fuzz_argv_slow(workdir: Path, data) -> None:
    argv = data.draw(st.one_of(any_argv(workdir),
                               check_argv(workdir, SMALL + ("scenario2", "scenario4")),
                               simulate_argv(workdir, SMALL + ("xenonite",))))
    _argv_case(workdir, argv)


# --- formula requests --------------------------------------------------------------------

BASE_REQUEST = {
    "semantics": "cx", "objects": {"thing": ["A", "B"]}, "facts": [["p3", "A"]],
    "promises": [{"atom": ["p1", "A"], "negated": False, "valid_at": 1030, "goal": "G1@R1"},
                 {"atom": ["p2", "B"], "valid_at": 1010, "goal": "G2@R2"}],
    "now": 1000, "lookahead": 31,
    "formula": "(and (p1 A) (p2 B) (forall (?x - thing) (or (p3 ?x) (not (p3 ?x)))))"}
JSON_VALUES = st.recursive(
    st.one_of(st.none(), st.booleans(), st.integers(-2, 10**6), st.just(10**4000),
              st.floats(allow_nan=False), st.sampled_from(["", "G@R", "(p)", "cx", "paper"]),
              st.text(max_size=8)),
    lambda inner: st.one_of(st.lists(inner, max_size=3),
                            st.dictionaries(st.text(max_size=6), inner, max_size=3)),
    max_leaves=8)
FORMULAS = st.sampled_from([
    "(p)", "(and)", "(or (p1 A) (p2 B))", "(not (p1 A))", "(imply (p1 A) (p2 B))",
    "(exists (?x ?y - thing) (p1 ?x))", "(= A B)", "(p ?x)", "(and (p", ")", "", "(xor (p))",
    "(forall (?a ?b ?c ?d ?e ?f - thing) (p ?a ?b ?c ?d ?e ?f))",
    "(forall (?x - nosuchtype) (p ?x))", "(" * 2000 + ")" * 2000])


@st.composite
def mutated_request(draw) -> bytes:
    """A formula request with a few fields replaced, removed or added, then serialised and
    possibly damaged as bytes (a BOM, invalid UTF-8, truncation, a huge number)."""
    req = json.loads(json.dumps(BASE_REQUEST))
    for _ in range(draw(st.integers(0, 3))):
        action = draw(st.sampled_from(("set", "drop", "add", "promise", "formula", "objects")))
        key = draw(st.sampled_from(sorted(BASE_REQUEST)))
        if action == "set":
            req[key] = draw(JSON_VALUES)
        elif action == "drop":
            req.pop(key, None)
        elif action == "add":
            req[draw(st.text(max_size=5))] = draw(JSON_VALUES)
        elif action == "formula":
            req["formula"] = draw(FORMULAS)
        elif action == "objects":
            req["objects"] = {"thing": [f"O{i}" for i in range(draw(st.integers(0, 40)))]}
        elif isinstance(req.get("promises"), list) and req["promises"] \
                and isinstance(req["promises"][0], dict):
            field = draw(st.sampled_from(("atom", "negated", "valid_at", "goal", "extra")))
            req["promises"][0][field] = draw(JSON_VALUES)
    text = json.dumps(req).encode()
    damage = draw(st.sampled_from(("none", "none", "bom", "bad-byte", "truncate", "digits")))
    if damage == "bom":
        text = b"\xef\xbb\xbf" + text
    elif damage == "bad-byte":
        text = text[:10] + b"\xff" + text[10:]
    elif damage == "truncate":
        text = text[:draw(st.integers(0, len(text)))]
    elif damage == "digits":
        text = text.replace(b'"now": 1000', b'"now": 1' + b"0" * 5000)
    return text


def _formula_case(root: Path, data: bytes, via_stdin: bool) -> None:
    if via_stdin:
        argv, got = ["formula", "-"], run_main(["formula", "-"], root, stdin=data)
    else:
        path = root / "request.json"
        path.write_bytes(data)
        argv = ["formula", str(path)]
        got = run_main(argv, root)
    assert_documented(argv, got, root)
    if got.code == 0:
        reply = json.loads(got.out)
        assert set(reply) == {"satisfied", "from", "until", "from_goals", "until_goals",
                              "formulable"}, reply


@settings(QUICK, max_examples=500)
@given(data=mutated_request(), via_stdin=st.booleans())
def test_fuzz_formula_requests(workdir: Path, data: bytes, via_stdin: bool) -> None:
    _formula_case(workdir, data, via_stdin)


@pytest.mark.slow
@settings(QUICK, max_examples=3000)
@given(data=mutated_request(), via_stdin=st.booleans())
def test_fuzz_formula_requests_slow(workdir: Path, data: bytes, via_stdin: bool) -> None:
    _formula_case(workdir, data, via_stdin)


# --- bmc and bfs agree -------------------------------------------------------------------

def verdicts(out: str) -> dict[str, str]:
    """property -> violated | holds | unknown, from the verdict table `check` prints (proved
    and 'no counterexample up to depth k' both hold up to the depth)."""
    found = {}
    for line in out.splitlines():
        words = line.split()
        if line.startswith("  ") and words and words[0] in PROPERTIES:
            status = words[1]
            found[words[0]] = {"violated": "violated", "unknown": "unknown"}.get(status, "holds")
    return found


@st.composite
def agreement_argv(draw, scenarios: tuple[str, ...], max_depth: int) -> list[str]:
    """A check that both engines can answer quickly: a small scenario, depth, timeout and
    semantics, some properties."""
    argv = [draw(st.sampled_from(scenarios)), "--depth", str(draw(st.integers(0, max_depth)))]
    timeout = draw(st.one_of(st.none(), st.just("off"), st.integers(0, 30)))
    if timeout == "off":
        argv.append("--no-timeouts")
    elif timeout is not None:
        argv += ["--pending-timeout", str(timeout)]
    argv += ["--semantics", draw(st.sampled_from(("cx", "paper")))]
    for p in draw(st.lists(st.sampled_from(PROPERTIES), max_size=3, unique=True)):
        argv += ["--property", p]
    return argv


def _agreement_case(root: Path, argv: list[str]) -> None:
    got = {engine: run_main(["check", *argv, "--engine", engine], root)
           for engine in ("bmc", "bfs")}
    for engine, outcome in got.items():
        assert outcome.code in {0, 1, 2} and "Traceback" not in outcome.err, \
            (argv, engine, outcome.code, outcome.err[-400:])
    table = {engine: verdicts(outcome.out) for engine, outcome in got.items()}
    assert table["bmc"] and set(table["bmc"]) == set(table["bfs"]), (argv, table)
    differ = {p: (v, table["bfs"][p]) for p, v in table["bmc"].items()
              if "unknown" not in (v, table["bfs"][p]) and v != table["bfs"][p]}
    assert not differ, (argv, differ)


@settings(QUICK, max_examples=60)
@given(argv=agreement_argv(SMALL, 8))
def test_fuzz_bmc_and_bfs_agree(workdir: Path, argv: list[str]) -> None:
    """Depth up to 8, so that the planted bug of bug-take-delayed-resource (found at depth 7)
    is inside the range: at depth 6 or less every verdict of these scenarios holds."""
    _agreement_case(workdir, argv)


@pytest.mark.slow
@settings(QUICK, max_examples=150)
@given(argv=agreement_argv(SMALL + ("bug-lock-kept-on-failure", "scenario2",
                                    "bug-reject-to-formulated"), 12))
def test_fuzz_bmc_and_bfs_agree_slow(workdir: Path, argv: list[str]) -> None:
    _agreement_case(workdir, argv)


def test_verdict_parsing_sees_a_violation(tmp_path: Path) -> None:
    """The agreement check reads the table: it must see the planted bug at depth 12 (the
    per-mutex lock answers take two steps more than depth 10 did)."""
    got = verdicts(run_main(["check", "bug-take-delayed-resource", "--depth", "12",
                             "--engine", "bfs"], tmp_path).out)
    assert got["resources_held_exclusively"] == "violated" and len(got) == len(PROPERTIES), got
