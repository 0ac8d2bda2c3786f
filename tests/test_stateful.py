"""Stateful Hypothesis tests: the executive as a RuleBasedStateMachine.

One `@rule` per executive step, named like the step, enabled (`@precondition`) when the
step's own guard admits some choice, which `data()` then picks; one `@invariant` per state
claim, named like its property; the step claims are checked on every transition taken.  Three
further rules ask z3 about the same run: whether each transition taken is a transition of the
encoding (`ask_z3_for_the_step`), whether the encoding has any successor the executive
lacks (`ask_z3_for_other_successors`), and, where the executive is stuck, whether the
encoding is too (`ask_z3_when_stuck`).  Whenever z3 is asked, each claim's symbolic form
must agree with its concrete check on the same states.

Which claims must hold depends on the scenario: on a catalogue entry, those it expects to hold
(for at most its depth of steps); on a random scenario, the claims no bug-free executive breaks
in any scenario.  A planted bug makes the machine fail: `test_machine_finds_planted_bug`.
"""
from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field, replace
from typing import Iterator

import pytest
import z3
from hypothesis import HealthCheck, settings
from hypothesis import strategies as st
from hypothesis.stateful import (
    RuleBasedStateMachine,
    initialize,
    invariant,
    precondition,
    rule,
    run_state_machine_as_test,
)

from promisecheck.encodings.layout import encode_state, state_equals
from promisecheck.encodings.transition import Encoding
from promisecheck.model.executive import (
    GUARDS,
    apply_step,
    enabled_steps,
    initial_state,
    next_event,
    successors,
)
from promisecheck.model.scenario import Scenario
from promisecheck.model.state import State, Step
from promisecheck.model.steps import BY_NAME, STEP_NAMES
from promisecheck.proofs.trace import format_trace
from promisecheck.properties.claims import CLAIMS, PROPERTIES, Claim
from promisecheck.scenarios.catalogue import CATALOGUE, Entry
from promisecheck.testing.agree import z3_successors
from promisecheck.testing.strategies import scenarios

ClaimKey = tuple[str, str]
"""(property, kind): timeout_soundness has a state claim and a step claim."""
ALL_CLAIMS: frozenset[ClaimKey] = frozenset((p, c.kind) for p in PROPERTIES for c in CLAIMS[p])
EXECUTIVE_INVARIANTS: frozenset[ClaimKey] = frozenset({
    ("resources_held_exclusively", "state"), ("lifecycle_legal", "step"),
    ("timeout_soundness", "state")})
"""Claims the executive keeps in every scenario unless a bug is planted: locks are exclusive,
goal modes change along the CX's transitions, urgency fires every timeout in time, withdrawn
promises and released locks do not linger.  The other claims depend on the scenario."""
COMPARE_EVERY = 4
"""ask_z3_for_other_successors asks z3 for all successors at most every this many steps, and
ask_z3_for_the_step waits for this many transitions (or a stuck state) to check them at once:
z3 then takes fewer of the run's steps."""
COUNTS: Counter[str] = Counter()


@pytest.fixture(scope="module", autouse=True)
def _report_counts() -> Iterator[None]:
    """Print how many runs, steps and z3 checks this module made (visible with -s)."""
    yield
    print(f"\n{__name__}: " + ", ".join(f"{k}={v}" for k, v in sorted(COUNTS.items())))


@dataclass(frozen=True)
class Case:
    """What one run of the machine explores: a scenario, the claims that must hold in it,
    how many executive steps it may take, and whether z3 is asked."""
    label: str
    scn: Scenario
    required: frozenset[ClaimKey]
    depth: int
    ask_z3: bool = True
    enc: Encoding | None = field(default=None, compare=False)

    def __repr__(self) -> str:
        need = ", ".join(sorted(f"{p}/{k}" for p, k in self.required)) or "none"
        return f"Case({self.label}, depth {self.depth}, must hold: {need})"

    def _repr_pretty_(self, p, cycle: bool) -> None:
        """Hypothesis prints the failing program with this (not the dataclass fields)."""
        p.text(repr(self))


# ============================================================================ enabled steps
def _durations(scn: Scenario) -> range:
    """Every duration any action of the scenario may take."""
    his = [a.duration[1] for sl in scn.slots for p in sl.plans for a in p.actions]
    return range(max(his, default=0) + 1)


def _arg_domain(scn: Scenario, s: State, arg: str | None, a: int | None) -> list[object]:
    """Every value of an argument kind worth asking a guard about: wider than the executive's
    own enumeration (all of the agent's slots, all resources, all durations)."""
    if arg is None:
        return [None]
    if arg == "goal":
        return list(scn.agent_slots[a])
    if arg == "resource":
        return list(scn.resources)
    if arg == "duration":
        return list(_durations(scn))
    nxt = next_event(scn, s)
    return [] if nxt is None else [nxt]


def guarded_steps(scn: Scenario, s: State, kind: str) -> list[Step]:
    """Every enabled step of one row of the step table, built from the executive's guard for
    that row over a wide argument domain."""
    row = BY_NAME[kind]
    agents = [None] if row.scope == "global" else range(len(s.agents))
    out = []
    for a in agents:
        for x in _arg_domain(scn, s, row.arg, a):
            args = (() if a is None else (a,)) + (() if row.arg is None else (x,))
            if GUARDS[kind](scn, s, *args):
                out.append(Step(kind, a, () if row.arg is None else ((row.arg, x),)))
    return out


# ============================================================================ the machine
class ExecutiveMachine(RuleBasedStateMachine):
    """The rules, invariants and z3 checks; subclasses say which cases it runs on."""

    def __init__(self) -> None:
        super().__init__()
        self.case: Case | None = None
        self.state: State | None = None
        self.path: list[tuple[Step, State]] = []
        self.unchecked: list[tuple[State, Step, State]] = []
        self.since_compare = 0
        self.stuck_checked = False
        self.solver: z3.Solver | None = None
        self.enabled: dict[State, dict[str, list[Step]]] = {}

    def start(self, case: Case) -> None:
        """Begin a run in the scenario's initial state."""
        self.case = case
        self.state = initial_state(case.scn)
        COUNTS[f"{type(self).__name__} runs"] += 1

    def z3(self) -> tuple[Encoding, z3.Solver]:
        """The encoding and one solver holding its transition relation and every claim's bad
        formula behind a literal; built at the first question (Hypothesis drops many runs
        before they get there)."""
        if self.solver is None:
            enc = self.case.enc or Encoding(self.case.scn)
            self.case = replace(self.case, enc=enc)
            self.solver = z3.Solver()
            self.solver.add(enc.transition(0))
            for _, c, lit in self.bad_literals():
                self.solver.add(z3.Implies(lit, c.symbolic(enc, 0)))
        return self.case.enc, self.solver

    def encoding(self) -> Encoding:
        """The encoding alone (z3_successors makes its own solver)."""
        if self.case.enc is None:
            self.case = replace(self.case, enc=Encoding(self.case.scn))
        return self.case.enc

    @staticmethod
    def bad_literals() -> list[tuple[str, Claim, z3.BoolRef]]:
        return [(p, c, z3.Bool(f"bad_{p}_{c.kind}")) for p in PROPERTIES for c in CLAIMS[p]]

    # ------------------------------------------------------------------------ taking steps
    def steps_of(self, kind: str) -> list[Step]:
        """The enabled steps of `kind`, none once the case's depth is used up (computed once
        per state: every precondition asks)."""
        if self.case is None or len(self.path) >= self.case.depth:
            return []
        if self.state not in self.enabled:
            self.enabled = {self.state: {k: guarded_steps(self.case.scn, self.state, k)
                                         for k in STEP_NAMES}}
        return self.enabled[self.state][kind]

    def take(self, kind: str, data: st.DataObject) -> None:
        """Pick an enabled step of `kind`, apply it, check the step claims on it."""
        scn, s = self.case.scn, self.state
        step = data.draw(st.sampled_from(self.steps_of(kind)), label=kind)
        s2 = apply_step(scn, s, step)
        for name, claim in self.claims("step"):
            msg = claim.concrete(scn, s, step, s2)
            assert msg is None, f"{name}: {msg}\n{self.trace(step, s2)}"
        self.path.append((step, s2))
        self.unchecked.append((s, step, s2))
        self.state, self.since_compare, self.stuck_checked = s2, self.since_compare + 1, False
        COUNTS[f"{type(self).__name__} steps"] += 1
        COUNTS[f"step {kind}"] += 1

    def claims(self, kind: str) -> list[tuple[str, Claim]]:
        return [(p, c) for p in PROPERTIES for c in CLAIMS[p]
                if c.kind == kind and (p, kind) in self.case.required]

    def trace(self, step: Step | None = None, after: State | None = None) -> str:
        """The run so far as a program (trace format), for assertion messages."""
        steps = [st for st, _ in self.path] + ([step] if step else [])
        states = [initial_state(self.case.scn)] + [s for _, s in self.path] + (
            [after] if after else [])
        return format_trace(self.case.scn, states, steps)

    @precondition(lambda self: self.steps_of("formulate_goals"))
    @rule(data=st.data())
    def formulate_goals(self, data: st.DataObject) -> None:
        self.take("formulate_goals", data)

    @precondition(lambda self: self.steps_of("expand_goal"))
    @rule(data=st.data())
    def expand_goal(self, data: st.DataObject) -> None:
        self.take("expand_goal", data)

    @precondition(lambda self: self.steps_of("request_locks"))
    @rule(data=st.data())
    def request_locks(self, data: st.DataObject) -> None:
        self.take("request_locks", data)

    @precondition(lambda self: self.steps_of("reject_goal"))
    @rule(data=st.data())
    def reject_goal(self, data: st.DataObject) -> None:
        self.take("reject_goal", data)

    @precondition(lambda self: self.steps_of("grant_lock"))
    @rule(data=st.data())
    def grant_lock(self, data: st.DataObject) -> None:
        self.take("grant_lock", data)

    @precondition(lambda self: self.steps_of("reject_lock"))
    @rule(data=st.data())
    def reject_lock(self, data: st.DataObject) -> None:
        self.take("reject_lock", data)

    @precondition(lambda self: self.steps_of("release_on_reject"))
    @rule(data=st.data())
    def release_on_reject(self, data: st.DataObject) -> None:
        self.take("release_on_reject", data)

    @precondition(lambda self: self.steps_of("dispatch_goal"))
    @rule(data=st.data())
    def dispatch_goal(self, data: st.DataObject) -> None:
        self.take("dispatch_goal", data)

    @precondition(lambda self: self.steps_of("share_promises"))
    @rule(data=st.data())
    def share_promises(self, data: st.DataObject) -> None:
        self.take("share_promises", data)

    @precondition(lambda self: self.steps_of("acquire_delayed"))
    @rule(data=st.data())
    def acquire_delayed(self, data: st.DataObject) -> None:
        self.take("acquire_delayed", data)

    @precondition(lambda self: self.steps_of("start_action"))
    @rule(data=st.data())
    def start_action(self, data: st.DataObject) -> None:
        self.take("start_action", data)

    @precondition(lambda self: self.steps_of("finish_action"))
    @rule(data=st.data())
    def finish_action(self, data: st.DataObject) -> None:
        self.take("finish_action", data)

    @precondition(lambda self: self.steps_of("fail_action"))
    @rule(data=st.data())
    def fail_action(self, data: st.DataObject) -> None:
        self.take("fail_action", data)

    @precondition(lambda self: self.steps_of("timeout_action"))
    @rule(data=st.data())
    def timeout_action(self, data: st.DataObject) -> None:
        self.take("timeout_action", data)

    @precondition(lambda self: self.steps_of("complete_goal"))
    @rule(data=st.data())
    def complete_goal(self, data: st.DataObject) -> None:
        self.take("complete_goal", data)

    @precondition(lambda self: self.steps_of("retract_goal"))
    @rule(data=st.data())
    def retract_goal(self, data: st.DataObject) -> None:
        self.take("retract_goal", data)

    @precondition(lambda self: self.steps_of("retry_next_child"))
    @rule(data=st.data())
    def retry_next_child(self, data: st.DataObject) -> None:
        self.take("retry_next_child", data)

    @precondition(lambda self: self.steps_of("reformulate_maintain"))
    @rule(data=st.data())
    def reformulate_maintain(self, data: st.DataObject) -> None:
        self.take("reformulate_maintain", data)

    @precondition(lambda self: self.steps_of("end_scenario"))
    @rule(data=st.data())
    def end_scenario(self, data: st.DataObject) -> None:
        self.take("end_scenario", data)

    @precondition(lambda self: self.steps_of("advance_time"))
    @rule(data=st.data())
    def advance_time(self, data: st.DataObject) -> None:
        self.take("advance_time", data)

    @precondition(lambda self: self.steps_of("stall_agent"))
    @rule(data=st.data())
    def stall_agent(self, data: st.DataObject) -> None:
        self.take("stall_agent", data)

    # ------------------------------------------------------------------------ invariants
    def check_state_claim(self, name: str) -> None:
        """The state claim of `name` on the current state, if the case requires it."""
        if (name, "state") not in self.case.required:
            return
        for claim in CLAIMS[name]:
            if claim.kind == "state":
                msg = claim.concrete(self.case.scn, self.state)
                assert msg is None, f"{name}: {msg}\n{self.trace()}"

    @invariant()
    def deadlock_freedom(self) -> None:
        self.check_state_claim("deadlock_freedom")

    @invariant()
    def promise_graph_acyclic(self) -> None:
        self.check_state_claim("promise_graph_acyclic")

    @invariant()
    def timeout_soundness(self) -> None:
        self.check_state_claim("timeout_soundness")

    @invariant()
    def resources_held_exclusively(self) -> None:
        self.check_state_claim("resources_held_exclusively")

    @invariant()
    def enabled_steps_are_the_guards(self) -> None:
        """enabled_steps (what successors and the simulator use) is exactly the union of the
        guards, kind by kind (what the rules' preconditions use)."""
        if len(self.path) >= self.case.depth:
            return
        scn, s = self.case.scn, self.state
        got = {st for kind in STEP_NAMES for st in self.steps_of(kind)}
        want = set(enabled_steps(scn, s))
        assert got == want, (sorted(x.label() for x in got ^ want), s.now)

    # ------------------------------------------------------------------------ z3
    @precondition(lambda self: self.case is not None and self.case.ask_z3 and self.unchecked
                  and (len(self.unchecked) >= COMPARE_EVERY or self.is_stuck()))
    @rule()
    def ask_z3_for_the_step(self) -> None:
        """Each transition taken since the last call is a transition of the encoding, and
        every claim's symbolic form agrees with its concrete check on it."""
        _, solver = self.z3()
        for s, step, s2 in self.unchecked:
            with solver:
                solver.add(self.fixed(s, step, s2))
                got = solver.check()
                assert got == z3.sat, (step.label(self.case.scn.agents), s.now, got)
                self.claims_agree(s, step, s2)
            COUNTS["z3 transitions"] += 1
        self.unchecked = []

    def fixed(self, s: State, step: Step, s2: State) -> z3.BoolRef:
        enc, _ = self.z3()
        return z3.And(state_equals(enc.sv(0), encode_state(enc.lay, s)), enc.step_equals(0, step),
                      state_equals(enc.sv(1), encode_state(enc.lay, s2)))

    def claims_agree(self, s: State, step: Step, s2: State) -> None:
        """Within fixed states and step: z3 finds each claim's bad formula satisfiable
        exactly when the concrete check reports a violation."""
        scn, (_, solver) = self.case.scn, self.z3()
        for p, c, lit in self.bad_literals():
            concrete = c.concrete(scn, s) if c.kind == "state" else c.concrete(scn, s, step, s2)
            got = solver.check(lit)
            assert (got == z3.sat) == (concrete is not None), (p, c.kind, got, concrete)

    @precondition(lambda self: self.case is not None and self.case.ask_z3
                  and self.since_compare >= COMPARE_EVERY)
    @rule()
    def ask_z3_for_other_successors(self) -> None:
        """z3's successors of the current state are exactly the executive's."""
        got = z3_successors(self.encoding(), self.state)
        want = set(successors(self.case.scn, self.state))
        assert got == want, sorted(x.label() for x, _ in got ^ want)
        self.since_compare = 0
        COUNTS["z3 successor sets"] += 1

    def is_stuck(self) -> bool:
        """No rule can take an executive step: the run ended, deadlocked or used its depth."""
        return not any(self.steps_of(k) for k in STEP_NAMES)

    @precondition(lambda self: self.case is not None and self.is_stuck())
    @rule()
    def ask_z3_when_stuck(self) -> None:
        """Where no rule can take a step (the run ended, deadlocked, or used up its depth):
        if the executive has no successor, neither has the encoding."""
        if self.stuck_checked or not self.case.ask_z3 or successors(self.case.scn, self.state):
            return
        got = z3_successors(self.encoding(), self.state, limit=1)
        assert got == set(), sorted(x.label() for x, _ in got)
        self.stuck_checked = True
        COUNTS["z3 stuck states"] += 1


def machine_for(cases: st.SearchStrategy[Case], name: str) -> type[ExecutiveMachine]:
    """An ExecutiveMachine whose runs start in a case drawn from `cases`."""
    class Machine(ExecutiveMachine):
        @initialize(case=cases)
        def load(self, case: Case) -> None:
            self.start(case)
    Machine.__name__ = Machine.__qualname__ = name
    return Machine


# ============================================================================ cases
_ENCODINGS: dict[str, Encoding] = {}


def entry_case(e: Entry, required: frozenset[ClaimKey] | None = None,
               ask_z3: bool = True) -> Case:
    """A catalogue entry; by default the claims it expects to hold, up to its depth."""
    if required is None:
        required = frozenset(k for k in ALL_CLAIMS if e.expected[k[0]] == "holds")
    enc = None
    if ask_z3:
        if e.name not in _ENCODINGS:
            _ENCODINGS[e.name] = Encoding(e.scenario())
        enc = _ENCODINGS[e.name]
    scn = enc.scn if enc is not None else e.scenario()
    return Case(e.name, scn, required, e.depth, ask_z3, enc)


def catalogue_cases() -> st.SearchStrategy[Case]:
    return st.sampled_from(CATALOGUE).map(entry_case)


def latency_case(e: Entry, latency: int) -> Case:
    """A catalogue entry with Options.latency > 0: its expected verdicts are for latency 0,
    so the claims every bug-free executive keeps are required."""
    key = f"{e.name}@latency{latency}"
    if key not in _ENCODINGS:
        _ENCODINGS[key] = Encoding(e.scenario().with_options(latency=latency))
    return Case(key, _ENCODINGS[key].scn, EXECUTIVE_INVARIANTS, e.depth, True, _ENCODINGS[key])


def latency_cases() -> st.SearchStrategy[Case]:
    unplanted = [e for e in CATALOGUE if not e.planted]
    return st.builds(latency_case, st.sampled_from(unplanted), st.sampled_from([1, 2]))


def random_cases(depth: int = 40, **sizes: object) -> st.SearchStrategy[Case]:
    """Random scenarios (plain and built for the handover), executive invariants required."""
    return st.one_of(scenarios(**sizes), scenarios(handover=True, **sizes)).map(
        lambda scn: Case("random", scn, EXECUTIVE_INVARIANTS, depth))


CatalogueMachine = machine_for(catalogue_cases(), "CatalogueMachine")
LatencyMachine = machine_for(latency_cases(), "LatencyMachine")
RandomMachine = machine_for(random_cases(max_goal_classes=3), "RandomMachine")
RandomMachineFullSize = machine_for(random_cases(60), "RandomMachineFullSize")


def runs(n: int, steps: int) -> settings:
    return settings(max_examples=n, stateful_step_count=steps, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                           HealthCheck.filter_too_much])


def test_catalogue_machine() -> None:
    run_state_machine_as_test(CatalogueMachine, settings=runs(20, 40))


def test_latency_machine() -> None:
    run_state_machine_as_test(LatencyMachine, settings=runs(10, 40))


def test_random_machine() -> None:
    run_state_machine_as_test(RandomMachine, settings=runs(15, 40))


@pytest.mark.slow
def test_catalogue_machine_long() -> None:
    run_state_machine_as_test(CatalogueMachine, settings=runs(100, 60))


@pytest.mark.slow
def test_random_machine_full_size() -> None:
    run_state_machine_as_test(RandomMachineFullSize, settings=runs(100, 80))


# ============================================================================ planted bugs
PLANTED_FAST = ("bug-promises-at-formulation",)
"""Planted entries the default profile shows the machine failing on; -m slow runs them all."""


def _planted_machine(e: Entry) -> type[ExecutiveMachine]:
    keys = frozenset(k for k in ALL_CLAIMS if k[0] == e.planted)
    return machine_for(st.just(entry_case(e, keys, ask_z3=False)), f"Planted_{e.planted}")


def _machine_fails_on(name: str, n: int) -> None:
    e = next(x for x in CATALOGUE if x.name == name)
    with pytest.raises(AssertionError) as err:
        run_state_machine_as_test(_planted_machine(e), settings=settings(
            runs(n, e.depth), database=None, derandomize=True))
    assert e.planted in str(err.value), (e.planted, str(err.value)[:500])
    COUNTS["planted bugs found"] += 1


@pytest.mark.parametrize("name", PLANTED_FAST)
def test_machine_finds_planted_bug(name: str) -> None:
    """The invariant machine is a check that can fail: on a planted bug it does."""
    _machine_fails_on(name, 200)


@pytest.mark.slow
@pytest.mark.parametrize("name", [e.name for e in CATALOGUE if e.planted in PROPERTIES])
def test_machine_finds_every_planted_bug(name: str) -> None:
    _machine_fails_on(name, 2000)


def test_the_machine_has_one_rule_per_row_of_the_step_table() -> None:
    """Each row of model/steps.py is a rule of its own name (a new row without one fails)."""
    rules = {name for name in STEP_NAMES if callable(getattr(ExecutiveMachine, name, None))}
    assert rules == set(STEP_NAMES), sorted(set(STEP_NAMES) - rules)
