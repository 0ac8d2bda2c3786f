"""Swarm search: bounded model checking from concrete states deep in simulated missions.

BMC from the initial state reaches the first few steps of a mission of a thousand.  Following
Holzmann's swarm verification for SPIN (many small, independent, differently seeded searches
that together cover more than one big search can in the same time), this engine simulates
many diverse missions (seeds, both schedulers, failure-injection rates), takes start states
spread over each mission (deduplicated), and asks BMC for `k` steps from each of them.  A
start state is a constant initial state, which the solver propagates at once: far cheaper
than a symbolic one.

One encoding (horizon: the missions' time bound plus k jumps) and one incremental z3 solver
serve every start: start state j is `lit_j ⇒ state_equals(sv(0), s_j)`, transition i is
`t_i ⇒ T(i)`, and a query at depth d assumes lit_j and t_0..t_{d-1} only, so a state without
successors (a deadlock) is still reachable at depth d < k, and clauses learned from one start
help the next.

Each mission is also judged as it stands: it is a run of the executive, so a property its own
states or steps violate is a counterexample cut at the violation (a promise broken in every
mission need not wait for a start state k steps before it).

A violation is the mission's prefix up to the start state plus the model's suffix, replayed
end to end on the executive from the scenario's initial state (`ScenarioSystem.confirm`):
only then is it reported, at depth = the whole trace's length.  Without one the verdict is
unknown ("not exhaustive"), never "no counterexample up to depth": the missions sample the
state space.  The depth of an unknown verdict is the depth checked on all paths from the
initial state when that was one of the starts, else -1.
"""
from __future__ import annotations

import random
import time
from dataclasses import dataclass, field
from typing import Callable, Iterator

import z3

from promisecheck.encodings.formula_z3 import z3_any
from promisecheck.encodings.layout import (
    decode_state,
    encode_state,
    max_jump,
    model_values,
    state_equals,
)
from promisecheck.encodings.transition import Encoding
from promisecheck.model.errors import PromisecheckError
from promisecheck.model.scenario import Scenario
from promisecheck.model.simulate import EFFECTS_FIRST, Chooser, Run, simulate
from promisecheck.model.state import State, Step
from promisecheck.proofs.bmc import BudgetExhausted, build_watch
from promisecheck.proofs.system import ScenarioSystem
from promisecheck.proofs.verdict import (
    INTERRUPT_REASONS,
    INTERRUPTED,
    UNKNOWN,
    VIOLATED,
    Counterexample,
    Progress,
    Verdict,
)
from promisecheck.properties.claims import PROPERTIES, check_run, claim_kinds, claims_of, violation_at

DEFAULT_K = 4
"""BMC steps from each start state (`check --engine swarm --depth`)."""
DEFAULT_STARTS = 4
"""Start states taken from each mission, spread over it."""
DEFAULT_START_LIMIT = 30.0
BMC_SHARE = 0.5
"""With a budget, the share of the time BMC from start states may take before a mission's
further starts are skipped (_SwarmRun.bmc_over_share): simulating and judging a mission costs
seconds on Xenonite 3 × 5, BMC from one start about ten, and the missions are the cheaper
diversity (the stalled-robot deadlock there is on the 8th mission)."""
"""Seconds one start state's BMC may take before the swarm gives it up and moves on."""
DEFAULT_MISSION_STEPS = 2000
"""A mission is cut after this many steps (a random-scheduler mission can run to 4000+)."""

FAILURE_RATES: tuple[tuple[str, float, float], ...] = (
    ("default", 0.02, 0.33), ("heavy", 0.25, 1.0), ("none", 0.0, 0.0))
"""(name, weight of stall_agent, weight of fail_action) against 1.0 for every other step:
the simulator's own rates, no failures, and many (a robot that may stall soon does)."""
SCHEDULERS = ("random", "effects-first")
SATURATED = 20
"""The swarm stops when this many missions in a row reach no state it has not seen (without
a budget or --missions it would otherwise never end on a small scenario)."""


@dataclass(frozen=True)
class Mission:
    """One member of the swarm: how its mission is simulated."""
    seed: int
    scheduler: str
    failures: str

    def describe(self) -> str:
        return f"seed {self.seed} {self.scheduler} failures {self.failures}"


def missions(count: int | None = None) -> Iterator[Mission]:
    """Seeds 0, 1, …, each with the next scheduler and failure rate in turn, so that any
    prefix of the swarm mixes them (SPIN's swarm varies its seeds and search orders the same
    way: independent members, different choices).  The first is the simulator's own default
    (random scheduler, default failure rates)."""
    i = 0
    while count is None or i < count:
        yield Mission(i, SCHEDULERS[i % len(SCHEDULERS)],
                      FAILURE_RATES[(i // len(SCHEDULERS)) % len(FAILURE_RATES)][0])
        i += 1


def mission_chooser(rng: random.Random, mission: Mission) -> Chooser:
    """Weighted random choice with the mission's failure rates; effects-first picks among
    the steps that end actions and goals first, as the simulator's own scheduler does."""
    rates = {name: (stall, fail) for name, stall, fail in FAILURE_RATES}
    stall, fail = rates[mission.failures]

    def weight(st: Step) -> float:
        return stall if st.name == "stall_agent" else fail if st.name == "fail_action" else 1.0

    def choose(steps: list[Step]) -> Step:
        if mission.scheduler == "effects-first":
            steps = [st for st in steps if st.name in EFFECTS_FIRST] or steps
        weights = [weight(st) for st in steps]
        if sum(weights) <= 0:
            weights = [1.0] * len(steps)
        return rng.choices(steps, weights)[0]
    return choose


def spread(length: int, n: int, rng: random.Random) -> list[int]:
    """n positions in 0..length (the mission's states), evenly spaced from a random offset,
    the last state always among them (a mission that ends in a deadlock ends there)."""
    if length <= 0 or n <= 0:
        return [0]
    gap = max(1, length // n)
    first = rng.randrange(gap)
    return sorted(set(range(first, length + 1, gap)) | {length})


@dataclass
class Coverage:
    """What the swarm looked at: reported with every verdict and progress line."""
    k: int
    missions: int = 0
    starts: int = 0
    distinct: int = 0
    deepest_start: int = 0

    def describe(self) -> str:
        return (f"{self.missions} missions, {self.distinct} distinct states seen, deepest "
                f"start at step {self.deepest_start}")


@dataclass
class SwarmProgress:
    """One line per finished job: a mission simulated or a start state searched."""
    seconds: float
    coverage: Coverage
    event: str
    open: list[str] = field(default_factory=list)


@dataclass
class Start:
    """A start state and the mission prefix that reaches it."""
    states: list[State]
    steps: list[Step]
    mission: Mission

    @property
    def state(self) -> State:
        return self.states[-1]


class Interrupted(KeyboardInterrupt):
    """z3 was interrupted in a query (Ctrl-C)."""


class _OutOfTime(Exception):
    """A query came back unknown because the budget ran out."""


class _StartTimedOut(Exception):
    """A query came back unknown because the start state's own time limit ran out."""


class StartSearch:
    """The one encoding and incremental solver every start state shares."""

    def __init__(self, scn: Scenario, k: int, max_start_now: int,
                 on_build: Callable[[str, int, int], None] | None = None) -> None:
        self.scn, self.k = scn, k
        self.system = ScenarioSystem(scn)
        self.enc = Encoding(scn, max_start_now + k * max_jump(scn), on_build)
        self.solver = z3.SolverFor("QF_BV")
        self.trans_lits = []
        for i in range(k):
            lit = z3.Bool(f"swarm_T@{i}")
            self.solver.add(z3.Implies(lit, self.enc.transition(i)))
            self.trans_lits.append(lit)
        self.starts = 0
        self.queries = 0
        self.timed_out = 0

    def warm_up(self, deadline: float | None) -> None:
        """Bit-blast the k transitions once (the first query's cost, seconds on Xenonite),
        so that no start state's own time limit pays for it."""
        if deadline is not None:
            left = deadline - time.monotonic()
            if left <= 0:
                raise _OutOfTime()
            self.solver.set("timeout", max(1, int(left * 1000)))
        if self.solver.check(*self.trans_lits) == z3.unknown:
            reason = self.solver.reason_unknown()
            early = deadline is None or time.monotonic() < deadline - 0.05
            if reason in INTERRUPT_REASONS and early:
                raise Interrupted(f"z3: {reason}")
            raise _OutOfTime()

    def bads(self, names: list[str], d: int) -> list[tuple[str, str, int, z3.BoolRef]]:
        """(property, kind, position, bad term) of every claim that can fire at depth d."""
        out = []
        for name in names:
            for claim in claims_of(name):
                if claim.kind == "state":
                    out.append((name, "state", d, claim.at(self.enc, d)))
                elif d > 0:
                    out.append((name, "step", d - 1, claim.at(self.enc, d - 1)))
        return out

    def ask(self, assume: list[z3.BoolRef], bad: z3.BoolRef, deadline: float | None,
            start_deadline: float) -> z3.CheckSatResult:
        """One query, limited by the budget's deadline and the start state's own."""
        self.queries += 1
        q = z3.Bool(f"swarm_q{self.queries}")
        self.solver.add(z3.Implies(q, bad))
        until = start_deadline if deadline is None else min(deadline, start_deadline)
        left = until - time.monotonic()
        if left <= 0:
            raise _OutOfTime() if until != start_deadline else _StartTimedOut()
        self.solver.set("timeout", max(1, int(left * 1000)))
        res = self.solver.check(*assume, q)
        if res == z3.unknown:
            reason = self.solver.reason_unknown()
            now = time.monotonic()
            if reason in INTERRUPT_REASONS and now < until - 0.05:
                raise Interrupted(f"z3: {reason}")
            if deadline is not None and now >= deadline - 0.05:
                raise _OutOfTime()
            raise _StartTimedOut()
        return res

    def search(self, start: Start, open_: list[str], deadline: float | None,
               limit: float = 1e9) -> tuple[dict[str, Counterexample], list[str], int]:
        """BMC for k steps from the start state (at most `limit` seconds): the confirmed
        counterexamples per property, the rejections, and the last depth fully checked."""
        start_deadline = time.monotonic() + limit
        try:
            return self._search(start, open_, deadline, start_deadline)
        except _StartTimedOut:
            self.timed_out += 1
            return {}, [], -1

    def _search(self, start: Start, open_: list[str], deadline: float | None,
                start_deadline: float) -> tuple[dict[str, Counterexample], list[str], int]:
        self.starts += 1
        lit = z3.Bool(f"swarm_start{self.starts}")
        self.solver.add(z3.Implies(lit, state_equals(self.enc.sv(0),
                                                     encode_state(self.enc.lay, start.state))))
        found: dict[str, Counterexample] = {}
        rejected: list[str] = []
        checked = -1
        for d in range(self.k + 1):
            names = [n for n in open_ if n not in found]
            bads = self.bads(names, d)
            assume = [lit] + self.trans_lits[:d]
            anyone = z3_any([b for *_, b in bads]) if bads else None
            if anyone is not None and self.ask(assume, anyone, deadline, start_deadline) == z3.sat:
                for name, kind, at, bad in bads:
                    if name in found or self.ask(assume, bad, deadline, start_deadline) != z3.sat:
                        continue
                    cex = self.confirm(start, self.solver.model(), name, kind, at)
                    if isinstance(cex, str):
                        rejected.append(f"{name}: {cex}")
                    else:
                        found[name] = cex
            checked = d
            if len(found) == len(open_):
                break
        return found, rejected, checked

    def confirm(self, start: Start, model: z3.ModelRef, name: str, kind: str, at: int
                ) -> Counterexample | str:
        """The prefix plus the decoded suffix, replayed as one trace from the initial state."""
        length = at + 1 if kind == "step" else at
        enc = self.enc
        try:
            steps = [enc.decode_step(model, t) for t in range(length)]
            states = [decode_state(enc.lay, model_values(enc.sv(t), model))
                      for t in range(length + 1)]
        except (PromisecheckError, ValueError, KeyError, IndexError) as exc:
            return f"the model does not decode to executive steps and states: {exc}"
        if states[0] != start.state:
            return "the model's state 0 is not the start state"
        return self.system.confirm(name, kind, start.steps + steps, start.states[:-1] + states)


def simulate_mission(scn: Scenario, mission: Mission, max_steps: int, deadline: float | None) -> Run:
    """The mission's run of the executive: its seed, scheduler and failure rates, at most
    `max_steps` steps, stopped at `deadline` (a time.monotonic() value)."""
    budget = None if deadline is None else max(0.01, deadline - time.monotonic())
    rng = random.Random(mission.seed)
    return simulate(scn, mission.seed, max_steps=max_steps, chooser=mission_chooser(rng, mission),
                    budget=budget)


def swarm(scn: Scenario, properties: tuple[str, ...] = PROPERTIES, k: int = DEFAULT_K,
          budget: float | None = None, progress: Callable[[object], None] | None = None,
          max_missions: int | None = None, starts_per_mission: int = DEFAULT_STARTS,
          mission_steps: int = DEFAULT_MISSION_STEPS,
          accept: Callable[[Counterexample], bool] | None = None,
          start_limit: float | None = None, check_missions: bool = True) -> dict[str, Verdict]:
    """Search for violations of `properties` by BMC for `k` steps from start states on
    simulated missions, until each is violated, the budget runs out, or `max_missions`
    missions are done.  `progress` gets a Progress while the encoding is built and a
    SwarmProgress per mission and per start state.  `accept` (benchmarks: hunting one
    particular violation) passes over the confirmed counterexamples it returns False for.
    `start_limit`: seconds one start state may take before the swarm moves on (default
    DEFAULT_START_LIMIT, or a tenth of the budget if that is less): many small jobs.
    `check_missions`: also judge each simulated mission itself (it is a run of the executive,
    so a violation on it is a counterexample as it stands, cut at the violation and replayed
    like BMC's); off, only BMC from the start states finds violations (tests of that path)."""
    t0 = time.monotonic()
    deadline = None if budget is None else t0 + budget
    cov = Coverage(k)
    verdicts: dict[str, Verdict] = {}
    open_ = list(properties)
    state = _SwarmRun(scn, k, cov, verdicts, open_, t0, deadline, progress, accept,
                      check_missions=check_missions)
    state.start_limit = start_limit if start_limit is not None else \
        DEFAULT_START_LIMIT if budget is None else min(DEFAULT_START_LIMIT, budget / 10)
    try:
        state.search = StartSearch(scn, k, scn.spec.horizon, build_watch(budget, progress))
        state.search.warm_up(deadline)
        state.tell("encoding built and bit-blasted")
        state.run(max_missions, starts_per_mission, mission_steps)
        return state.close(state.exhausted_reason())
    except (KeyboardInterrupt, Interrupted):
        return state.close(INTERRUPTED)
    except BudgetExhausted as exc:
        return state.close(str(exc))
    except _OutOfTime:
        return state.close(state.exhausted_reason(f"time budget of {budget:g} s ran out; "))


@dataclass
class _SwarmRun:
    """One swarm call's bookkeeping."""
    scn: Scenario
    k: int
    cov: Coverage
    verdicts: dict[str, Verdict]
    open_: list[str]
    t0: float
    deadline: float | None
    progress: Callable[[object], None] | None
    accept: Callable[[Counterexample], bool] | None = None
    search: StartSearch | None = None
    passed_over: int = 0
    start_limit: float = 1e9
    init_checked: int = -1
    saturated: bool = False
    bmc_seconds: float = 0.0
    rejected: list[str] = field(default_factory=list)
    check_missions: bool = True

    def tell(self, event: str) -> None:
        if self.progress is not None:
            self.progress(SwarmProgress(time.monotonic() - self.t0, self.cov, event,
                                        list(self.open_)))

    def out_of_time(self) -> bool:
        return self.deadline is not None and time.monotonic() >= self.deadline

    def run(self, max_missions: int | None, per_mission: int, mission_steps: int) -> None:
        seen: set[State] = set()
        used: set[State] = set()
        stale = 0
        for mission in missions(max_missions):
            if not self.open_ or self.out_of_time() or stale >= SATURATED:
                self.saturated = stale >= SATURATED
                return
            sim = simulate_mission(self.scn, mission, mission_steps, self.deadline)
            stale = 0 if any(s not in seen for s in sim.states) else stale + 1
            seen.update(sim.states)
            self.cov.missions += 1
            self.cov.distinct = len(seen)
            self.tell(f"mission {mission.describe()}: {len(sim.steps)} steps, {sim.status}")
            if self.check_missions:
                self.judge_mission(sim, mission)
            rng = random.Random(mission.seed)
            positions = spread(len(sim.steps), per_mission, rng)
            for n, pos in enumerate(reversed(positions)):   # the deepest first: the mission's end
                if not self.open_ or self.out_of_time():
                    return
                if n > 0 and self.bmc_over_share():
                    break
                if sim.states[pos] in used:
                    continue
                used.add(sim.states[pos])
                t = time.monotonic()
                self.one_start(Start(sim.states[:pos + 1], sim.steps[:pos], mission), pos)
                self.bmc_seconds += time.monotonic() - t

    def bmc_over_share(self) -> bool:
        """With a budget: BMC from start states has had more than BMC_SHARE of the time so
        far, so the mission's further starts give way to the next mission (each mission still
        gets its deepest start).  Without a budget every start runs (a fixed amount of work)."""
        return (self.deadline is not None
                and self.bmc_seconds > BMC_SHARE * (time.monotonic() - self.t0))

    def judge_mission(self, sim: Run, mission: Mission) -> None:
        """The open properties' concrete checks on the mission itself; each violation, cut at
        its position, is confirmed by the same replay as BMC's counterexamples."""
        hits = check_run(self.scn, sim.states, sim.steps, tuple(self.open_))
        found: dict[str, Counterexample] = {}
        for name, hit in hits.items():
            if hit is None:
                continue
            i = hit[0]
            kind = next(kd for kd in claim_kinds(name)
                        if violation_at(self.scn, name, kd, sim.states, sim.steps, i))
            end = i + 1 if kind == "step" else i
            cex = self.search.system.confirm(name, kind, sim.steps[:end], sim.states[:end + 1])
            if isinstance(cex, str):
                self.rejected.append(f"{name}: {cex}")
            else:
                found[name] = cex
        self.record(found)
        if found:
            self.tell(f"mission {mission.describe()} itself: " + "; ".join(
                f"{n} violated at step {len(c.steps)}" for n, c in found.items()))

    def record(self, found: dict[str, Counterexample]) -> dict[str, Counterexample]:
        """Verdicts for the confirmed counterexamples `accept` takes; those it took."""
        if self.accept is not None:
            kept = {n: c for n, c in found.items() if self.accept(c)}
            self.passed_over += len(found) - len(kept)
            found = kept
        for name, cex in found.items():
            self.verdicts[name] = Verdict(name, VIOLATED, len(cex.steps), cex.message, cex,
                                          seconds=time.monotonic() - self.t0)
            self.open_.remove(name)
        return found

    def one_start(self, start: Start, pos: int) -> None:
        found, rejected, checked = self.search.search(start, self.open_, self.deadline,
                                                      self.start_limit)
        if pos == 0:
            self.init_checked = max(self.init_checked, checked)
        self.cov.starts += 1
        self.cov.deepest_start = max(self.cov.deepest_start, pos)
        self.rejected += rejected
        found = self.record(found)
        what = "; ".join(f"{n} violated at depth {len(c.steps)} (prefix {pos} + BMC "
                         f"{len(c.steps) - pos})" for n, c in found.items()) or (
            "no violation" if checked >= 0 else f"gave up after {self.start_limit:g} s")
        self.tell(f"start at step {pos} of mission {start.mission.describe()}: {what}")

    def exhausted_reason(self, why: str = "") -> str:
        note = f"; {len(self.rejected)} counterexamples rejected ({self.rejected[0]})" \
            if self.rejected else ""
        sat = f"; the last {SATURATED} missions found no new state" if self.saturated else ""
        if self.search is not None and self.search.timed_out:
            sat += f"; {self.search.timed_out} start states gave up after {self.start_limit:g} s"
        return (f"{why}swarm: no violation found in {self.cov.starts} start states × {self.k} "
                f"steps (not exhaustive; {self.cov.describe()}{sat}){note}")

    def close(self, reason: str) -> dict[str, Verdict]:
        for name in list(self.open_):
            self.verdicts[name] = Verdict(name, UNKNOWN, self.init_checked, reason,
                                          seconds=time.monotonic() - self.t0)
            self.open_.remove(name)
        return self.verdicts


__all__ = ["swarm", "missions", "Mission", "simulate_mission", "Coverage", "SwarmProgress",
           "StartSearch", "Start", "spread", "mission_chooser", "DEFAULT_K", "DEFAULT_STARTS",
           "DEFAULT_MISSION_STEPS", "FAILURE_RATES", "Progress"]
