"""The cross-checks the mutants must fail, each as `run(input) -> disagreement | None` on one
input and `search(space) -> (input, disagreement) | None` over a search space.

- one_step_agreement: from a state a seeded random walk reaches, z3's labelled successors
  (encodings.agree.z3_successors) equal executive.successors.
- trace_inclusion: a seeded simulated run is a path of the encoding.
- formula_agreement: model/formula.py and encodings/formula_z3.py give the same sat, From,
  Until, goal lists and lookahead test (Hypothesis searches formulas and worlds).
- catalogue_verdicts: proofs.bmc.bmc gives a catalogue entry's expected verdict for a property.

Every function looks its collaborators up through their modules at call time, so a mutant
patched into a module is what runs; encodings are built fresh per search (Encoding caches its
transition relation per instance).
"""
from __future__ import annotations

from dataclasses import dataclass, field, fields, is_dataclass
from typing import Callable, Iterator

import z3
from hypothesis import HealthCheck, find, settings
from hypothesis import strategies as st
from hypothesis.errors import NoSuchExample
from test_formula import GOALS, NOW, STATIC_CASES, active_views, ground_formulas, worlds
from test_formula_z3 import py_view, z3_view
from test_til_planning import door

from promisecheck.encodings import formula_z3, layout, transition
from promisecheck.model import executive, formula, simulate
from promisecheck.model.formula import GNode
from promisecheck.model.scenario import Options, Scenario, compile_scenario
from promisecheck.proofs import bmc
from promisecheck.scenarios.catalogue import Mini, entry, mini_spec
from promisecheck.testing import agree

WIDTH = 12
"""Bit width of times in the formula agreement (as in tests/test_formula_z3.py)."""
LOOKAHEADS = (0, 1, 7, 31, 5000)

EXTRA: dict[str, Mini] = {
    "failing-start": Mini(start_may_fail=True, options=Options(pending_timeout=30)),
    "handover": Mini(clean_needs_machine=True),
    "latency": Mini(options=Options(latency=2)),
    "latency-rejection": Mini(starters=("WALL-E", "R2D2"), cleaners=(),
                              options=Options(latency=1)),
}
"""Scenarios besides the catalogue's, without planted-bug flags (the catalogue's failure and
handover scenarios carry one): a start-machine that may fail; CleanMachine needing M1, so
R2D2 takes M1 over from WALL-E by the PROMISE-M1 handover in every run; scenario3 with
answers, plans and replication up to 2 s late; mutual-rejection's two starters with 1 s."""


BUILT: dict[str, Callable[[], Scenario]] = {"til-door": lambda: door(5)}
"""Scenarios built in Python: the door of tests/test_til_planning.py with Options.til_planning
and the promise exactly at the boundary (B's PASS fails planning iff A dispatched first)."""


def scenario(key: str) -> Scenario:
    """A catalogue entry by name, or one of EXTRA or BUILT."""
    if key in EXTRA:
        return compile_scenario(mini_spec(key, EXTRA[key]))
    if key in BUILT:
        return BUILT[key]()
    return entry(key).scenario()


@dataclass
class Context:
    """One search's encodings, built on first use (inside the mutant's patch, if any)."""
    encodings: dict[str, transition.Encoding] = field(default_factory=dict)
    scenarios: dict[str, Scenario] = field(default_factory=dict)

    def scn(self, key: str) -> Scenario:
        if key not in self.scenarios:
            self.scenarios[key] = scenario(key)
        return self.scenarios[key]

    def enc(self, key: str) -> transition.Encoding:
        if key not in self.encodings:
            self.encodings[key] = transition.Encoding(self.scn(key))
        return self.encodings[key]


Input = tuple
"""One input of a cross-check: (scenario, seed, length), (formula, world, semantics) or
(catalogue entry, property, depth)."""
Found = tuple[Input, str]
"""(the input the cross-check failed on, what disagreed)."""
Space = object
"""Where a search looks: (scenario, seeds, length), a semantics, or one catalogue input."""


@dataclass(frozen=True)
class CrossCheck:
    name: str
    doc: str
    run: Callable[[Context, Input], str | None]
    search: Callable[[Context, Space], Found | None]


# ------------------------------------------------------------------------ one-step agreement
def _walk_state(ctx: Context, key: str, seed: int, length: int):
    """The state a seeded random walk of at most `length` steps ends in (as test_agree.py)."""
    return simulate.simulate(ctx.scn(key), seed, max_steps=length, scheduler="random").final


def diff(a: object, b: object, path: str = "") -> list[str]:
    """Where two states (dataclasses, tuples, sets) differ, as 'path: a != b' lines."""
    if a == b:
        return []
    if is_dataclass(a) and type(a) is type(b):
        return [d for f in fields(a) for d in diff(getattr(a, f.name), getattr(b, f.name),
                                                      f"{path}.{f.name}")]
    if isinstance(a, tuple) and isinstance(b, tuple) and len(a) == len(b):
        return [d for i, (x, y) in enumerate(zip(a, b)) for d in diff(x, y, f"{path}[{i}]")]
    return [f"{path.lstrip('.')}: {a!r} != {b!r}"]


def _successor_diff(scn: Scenario, got: set, want: set) -> str:
    """Steps only one side has; for a step both have, how its next states differ."""
    z3_next: dict = {}
    ex_next: dict = {}
    for side, pairs in ((z3_next, got), (ex_next, want)):
        for st, s2 in pairs:
            side.setdefault(st, set()).add(s2)
    labels = lambda steps: sorted(st.label(scn.agents) for st in steps)  # noqa: E731
    out = [f"only {side} {labels(steps)}" for side, steps in (
        ("z3", z3_next.keys() - ex_next.keys()), ("executive", ex_next.keys() - z3_next.keys()))
        if steps]
    for st in sorted(z3_next.keys() & ex_next.keys(), key=lambda x: x.label(scn.agents)):
        mine, theirs = z3_next[st] - ex_next[st], ex_next[st] - z3_next[st]
        if mine or theirs:
            out.append(f"after {st.label(scn.agents)}: {len(z3_next[st])} z3 next state(s), "
                       f"{len(ex_next[st])} executive")
        if mine:
            other = min(theirs or ex_next[st], key=repr)
            out[-1] += ", z3 vs executive " + "; ".join(diff(min(mine, key=repr), other)[:3])
    return ", ".join(out)


def one_step_run(ctx: Context, inp: Input) -> str | None:
    """z3_successors == executive.successors in the walk's state.  z3 is asked for at most
    one successor more than the executive has, so a loose frame cannot make it enumerate
    thousands."""
    key, seed, length = inp
    scn = ctx.scn(key)
    s = _walk_state(ctx, key, seed, length)
    want = set(executive.successors(scn, s))
    try:
        got = agree.z3_successors(ctx.enc(key), s, limit=len(want) + 1)
    except layout.Unsupported as exc:
        return f"t={s.now}: the executive's state has no encoding: {exc}"
    if got == want:
        return None
    return f"t={s.now}: " + _successor_diff(scn, got, want)


def one_step_search(ctx: Context, space: Space) -> Found | None:
    """space = (scenario, seeds, walk length): every state of every walk, in order."""
    key, seeds, length = space
    for seed in seeds:
        run = simulate.simulate(ctx.scn(key), seed, max_steps=length, scheduler="random")
        for i in range(len(run.states)):
            msg = one_step_run(ctx, (key, seed, i))
            if msg:
                return (key, seed, i), msg
    return None


# ------------------------------------------------------------------------ trace inclusion
def trace_run(ctx: Context, inp: Input) -> str | None:
    """The seeded run, step by step and state by state, is satisfiable in the encoding."""
    key, seed, length = inp
    enc = ctx.enc(key)
    run = simulate.simulate(enc.scn, seed, max_steps=length, scheduler="random")
    parts = []
    for i, (step, s2) in enumerate(zip(run.steps, run.states[1:])):
        try:
            values = layout.encode_state(enc.lay, s2)
        except layout.Unsupported as exc:
            return f"state {i + 1} (after {step.name}) has no encoding: {exc}"
        parts.append(z3.And(enc.transition(i), enc.step_equals(i, step),
                            layout.state_equals(enc.sv(i + 1), values)))
    solver = z3.Solver()
    solver.add(enc.init(enc.sv(0)), *parts)
    if solver.check() == z3.sat:
        return None
    i = _first_unsat_prefix(enc, parts)
    return (f"the {len(run.steps)}-step run ({run.status}) is not a path of the encoding: "
            f"transition {i}, {run.steps[i].label(enc.scn.agents)} at t={run.states[i].now}, "
            "is not one")


def _first_unsat_prefix(enc: transition.Encoding, parts: list[z3.BoolRef]) -> int:
    """The index of the first transition that makes the path unsatisfiable."""
    solver = z3.Solver()
    solver.add(enc.init(enc.sv(0)))
    for i, part in enumerate(parts):
        solver.add(part)
        if solver.check() == z3.unsat:
            return i
    raise AssertionError("the whole path is unsatisfiable but no prefix is")


def trace_search(ctx: Context, space: Space) -> Found | None:
    """space = (scenario, seeds, run length)."""
    key, seeds, length = space
    for seed in seeds:
        msg = trace_run(ctx, (key, seed, length))
        if msg:
            return (key, seed, length), msg
    return None


# ------------------------------------------------------------------------ formula agreement
def _encode(g: GNode, world, semantics: str) -> formula_z3.ZPromised:
    """The z3 From/Until with constants: promise i has key i and is present iff active."""
    facts, now, promises = world
    table: dict = {}
    for i, (atom, negated, valid_at, active) in enumerate(promises):
        table.setdefault(atom, []).append(formula_z3.ZPromise(
            i, z3.BoolVal(active), negated, z3.BitVecVal(valid_at, WIDTH)))
    return formula_z3.z3_promised_times(g, lambda a: z3.BoolVal(a in facts),
                                        lambda a: table.get(a, []),
                                        z3.BitVecVal(now, WIDTH), semantics)


def _lookaheads(p: formula.Promised, now: int) -> tuple[int, ...]:
    """LOOKAHEADS and the edges of the window at p's From: F − now and F − now + 1."""
    if p.from_ is None or p.from_ < now:
        return LOOKAHEADS
    return LOOKAHEADS + (p.from_ - now, p.from_ - now + 1)


def formula_run(ctx: Context, inp: Input) -> str | None:
    """Python and z3 agree on sat, From, Until, goal lists and the lookahead test (with and
    without promises) at every lookahead of `_lookaheads`."""
    g, world, semantics = inp
    facts, now, promises = world
    want_p = formula.promised_times(g, facts, active_views(promises), now, semantics)
    zp = _encode(g, world, semantics)
    got, want = z3_view(zp), py_view(want_p, GOALS.index)
    if got != want:
        return f"{semantics} {g}: z3 {got}, model {want}"
    for lt in _lookaheads(want_p, now):
        for enabled in (True, False):
            z = formula_z3.z3_formulable(zp, z3.BitVecVal(now, WIDTH), lt, semantics, enabled)
            got_f = z3.is_true(z3.simplify(z))
            want_f = formula.formulable(want_p, now, lt, semantics, enabled)
            if got_f != want_f:
                return (f"{semantics} lookahead {lt} (promises {enabled}) at now={now} on "
                        f"{want_p}: z3 {got_f}, model {want_f}")
    return None


FORMULA_DEPTH = 2
"""Nesting depth of the searched formulas: deep enough for a negation under a connective,
shallow enough that Hypothesis shrinks a counterexample in seconds."""
FORMULA_SETTINGS = settings(max_examples=1000, deadline=None, database=None,
                            suppress_health_check=[HealthCheck.too_slow])


def static_inputs(semantics: str) -> Iterator[Input]:
    """The worked examples of docs/cx.md §5.6 (tests/test_formula.py) as inputs."""
    for case in STATIC_CASES[semantics]:
        facts, views = case.world()
        promises = tuple((p.atom, p.negated, p.valid_at, True) for p in views)
        yield case.node(), (facts, NOW, promises), semantics


def formula_hypothesis_search(ctx: Context, semantics: str) -> Found | None:
    """Hypothesis looks for a formula and a world on which they disagree (and shrinks it)."""
    inputs = st.tuples(ground_formulas(FORMULA_DEPTH), worlds()).map(
        lambda gw: (gw[0], gw[1], semantics))
    try:
        inp = find(inputs, lambda i: formula_run(ctx, i) is not None, settings=FORMULA_SETTINGS)
    except NoSuchExample:
        return None
    return inp, formula_run(ctx, inp)


def formula_search(ctx: Context, space: Space) -> Found | None:
    """space = semantics: the worked examples first, then Hypothesis."""
    for inp in static_inputs(space):
        msg = formula_run(ctx, inp)
        if msg:
            return inp, msg
    return formula_hypothesis_search(ctx, space)


# ------------------------------------------------------------------------ catalogue verdicts
def catalogue_run(ctx: Context, inp: Input) -> str | None:
    """bmc on a catalogue entry to `depth` for one property gives the entry's verdict: no
    counterexample up to depth for a `holds` entry, a violation for a `violated` one (so
    `depth` must reach the violation)."""
    key, prop, depth = inp
    want = entry(key).expected[prop]
    v = bmc.bmc(ctx.scn(key), (prop,), depth)[prop]
    got = {bmc.VIOLATED: "violated", bmc.HOLDS_TO_DEPTH: "holds"}.get(v.status, v.status)
    if got == want:
        return None
    return f"{prop} on {key} to depth {depth}: {v.describe()}; expected {want}"


def catalogue_search(ctx: Context, space: Space) -> Found | None:
    """space = (entry, property, depth): one bmc run."""
    msg = catalogue_run(ctx, space)
    return (space, msg) if msg else None


CHECKS: dict[str, CrossCheck] = {c.name: c for c in (
    CrossCheck("one_step_agreement", "z3 successors == executive successors on walked states",
               one_step_run, one_step_search),
    CrossCheck("trace_inclusion", "a simulated run is a path of the encoding",
               trace_run, trace_search),
    CrossCheck("formula_agreement", "model/formula.py == encodings/formula_z3.py",
               formula_run, formula_search),
    CrossCheck("catalogue_verdicts", "bmc gives the catalogue's expected verdict",
               catalogue_run, catalogue_search),
)}

