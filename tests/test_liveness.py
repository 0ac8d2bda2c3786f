"""Liveness (properties/liveness.py, proofs/lasso.py): abstract time is exact, waits that
never end are found as replayed lassos, and with a pending timeout the same wait ends."""
from __future__ import annotations

import json
from dataclasses import replace
from types import SimpleNamespace

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from promisecheck.cli.main import main
from promisecheck.model.abstraction import abstract_state, abstract_step
from promisecheck.model.executive import successors
from promisecheck.model.scenario import Scenario, compile_scenario
from promisecheck.model.state import AgentState, Goal, GoalRef, Mode, Phase, State
from promisecheck.proofs.lasso import check_liveness, lasso_violation
from promisecheck.proofs.trace import read_itf, replay, step_from_itf
from promisecheck.proofs.verdict import Counterexample
from promisecheck.scenarios.catalogue import entry
from promisecheck.testing.strategies import reachable_states, scenarios

LIVE = ("goals_finish", "waits_end", "no_livelock")


def _t(t: int, d: int) -> int:
    return t if t < 0 else t + d


def _ref(r: GoalRef, d: int) -> GoalRef:
    return replace(r, formulated_at=_t(r.formulated_at, d))


def _goal(g: Goal | None, d: int) -> Goal | None:
    if g is None:
        return None
    return replace(g, formulated_at=_t(g.formulated_at, d), dispatched_at=_t(g.dispatched_at, d),
                   from_goals=frozenset(_ref(r, d) for r in g.from_goals),
                   promised_from=_t(g.promised_from, d), ends_at=_t(g.ends_at, d),
                   waiting_since=_t(g.waiting_since, d), asked_at=_t(g.asked_at, d))


def shifted(s: State, d: int) -> State:
    """The same state d seconds later: every time moves by d."""
    def agent(ag: AgentState) -> AgentState:
        orphans = frozenset(replace(p, goal=_ref(p.goal, d), valid_at=_t(p.valid_at, d))
                            for p in ag.orphans)
        return replace(ag, cycle_start=_t(ag.cycle_start, d), burst_at=_t(ag.burst_at, d),
                       goal=_goal(ag.goal, d), orphans=orphans)
    return replace(s, now=s.now + d, agents=tuple(agent(a) for a in s.agents),
                   timers=frozenset((t + d, atom, v) for t, atom, v in s.timers))


def abstract_successors(scn: Scenario, s: State) -> set:
    return {(abstract_step(s, step), abstract_state(scn, s2)) for step, s2 in successors(scn, s)}


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.data(), st.integers(1, 500))
def test_abstract_time_is_exact_under_shifts(data, d):
    """A state and the same state d seconds later have the same abstraction, and so have
    their successors, step for step (steps' times taken relative to now)."""
    reached = data.draw(reachable_states(scenarios(), max_steps=14))
    scn, s = reached.scn, reached.state
    t = shifted(s, d)
    assert abstract_state(scn, s) == abstract_state(scn, t)
    assert abstract_successors(scn, s) == abstract_successors(scn, t), (s, d)


def _waiting_since(s: State, a: int, age: int) -> State:
    """Agent a's goal has waited `age` seconds."""
    g = s.agents[a].goal
    agents = list(s.agents)
    agents[a] = replace(agents[a], goal=replace(g, waiting_since=s.now - age))
    return replace(s, agents=tuple(agents))


def _stuck_wait() -> tuple[State, int]:
    """The state where the dependent waits for the failed promiser, and the dependent."""
    v = check_liveness(_with_timeout(None), ("waits_end",))["waits_end"]
    s = v.trace.states[-1]
    a = next(i for i, ag in enumerate(s.agents) if ag.goal is not None and not ag.goal.running
             and ag.phase != Phase.STALLED)
    return replace(s, now=s.now + 100), a


def test_a_time_beyond_the_cap_is_not_told_apart():
    """With a 30 s timeout, waits of cap + 1 and cap + 20 s: same abstraction, and the same
    abstraction of every successor (both may time out)."""
    from promisecheck.model.abstraction import time_cap
    scn = _with_timeout(30)
    s, a = _stuck_wait()
    far, farther = _waiting_since(s, a, time_cap(scn) + 1), _waiting_since(s, a, time_cap(scn) + 20)
    assert abstract_state(scn, far) == abstract_state(scn, farther)
    got = abstract_successors(scn, far)
    assert got == abstract_successors(scn, farther), got
    assert any(st.name == "timeout_action" for st, _ in got), got


def test_a_cap_below_the_timeout_would_not_be_exact(monkeypatch):
    """The check above can fail: with the cap at 2 s (below the 30 s timeout) waits of 25 and
    35 s look the same, but only the older one times out."""
    from promisecheck.model import abstraction
    scn = _with_timeout(30)
    s, a = _stuck_wait()
    monkeypatch.setattr(abstraction, "time_cap", lambda scn: 2)
    young, old = _waiting_since(s, a, 25), _waiting_since(s, a, 35)
    assert abstract_state(scn, young) == abstract_state(scn, old)
    assert abstract_successors(scn, young) != abstract_successors(scn, old)


def _with_timeout(t: int | None) -> Scenario:
    spec = entry("bug-no-timeout-promiser-fails").scenario().spec
    return compile_scenario(replace(spec, options=replace(spec.options, pending_timeout=t)))


def test_a_promiser_that_fails_leaves_the_dependent_waiting_forever():
    """No timeout: the dependent's collect waits forever (a lasso that stutters in a state
    where nothing is enabled), and its goal never finishes."""
    got = check_liveness(_with_timeout(None), LIVE)
    for name in ("waits_end", "goals_finish"):
        v = got[name]
        assert v.status == "violated" and v.trace.loop == len(v.trace.states) - 1, v
    assert "collect-processite" in got["waits_end"].reason, got["waits_end"].reason


def test_with_a_pending_timeout_every_wait_ends():
    """The same scenario with a 30 s pending timeout: the whole abstract graph is explored and
    no fair lasso keeps a wait going (the paper's execution monitoring at work)."""
    got = check_liveness(_with_timeout(30), LIVE)
    for name in ("waits_end", "goals_finish"):
        assert got[name].status == "no counterexample up to depth", got[name]
        assert "all" in got[name].reason and "explored" in got[name].reason, got[name].reason


def _scenario4(locks: str) -> Scenario:
    spec = entry("scenario4").scenario().spec
    return compile_scenario(replace(spec, options=replace(spec.options, locks=locks)))


def test_a_stalled_robot_holding_the_machine_makes_the_other_retry_forever():
    """scenario4 with atomic locks: WALL-E stalls holding M1; R2D2 formulates START-MACHINE and
    is rejected every cycle, forever: a lasso of formulate/reject/retract/advance_time after
    the stall.  (With per-mutex locks, the default, scenario4 has a second livelock without
    any stall, the two START-MACHINEs rejecting each other as in mutual-rejection; which of
    the two the search returns depends on set order, so the stall is pinned here.)"""
    v = check_liveness(_scenario4("atomic"), ("no_livelock",))["no_livelock"]
    assert v.status == "violated" and v.trace.loop < len(v.trace.states) - 1, v
    cycle = {st.name for st in v.trace.steps[v.trace.loop:]}
    assert {"formulate_goals", "reject_goal", "advance_time"} <= cycle, cycle
    assert "stall_agent" in {st.name for st in v.trace.steps[:v.trace.loop]}, v.trace.steps


def test_scenario4_livelocks_under_per_mutex_locks_too():
    """Per-mutex locks: a lasso of rejections (reject_goal after the stall, or
    reject_lock/release_on_reject of the mutual rejection); no goal is dispatched on it."""
    v = check_liveness(_scenario4("per-mutex"), ("no_livelock",))["no_livelock"]
    assert v.status == "violated" and v.trace.loop < len(v.trace.states) - 1, v
    cycle = {st.name for st in v.trace.steps[v.trace.loop:]}
    assert {"formulate_goals", "retract_goal", "advance_time"} <= cycle, cycle
    assert cycle & {"reject_goal", "release_on_reject"}, cycle
    assert "dispatch_goal" not in cycle, cycle


def test_scenario3_has_no_lasso():
    got = check_liveness(entry("scenario3").scenario(), LIVE)
    assert all(v.status == "no counterexample up to depth" for v in got.values()), got


def test_replay_checks_that_the_lasso_closes(tmp_path, capsys):
    trace = tmp_path / "l.itf.json"
    assert main(["check", "scenario4", "--property", "no_livelock", "--trace", str(trace)]) == 1
    doc = json.loads(trace.read_text())
    assert isinstance(doc["loop"], int) and doc["loop"] < len(doc["states"]) - 1, doc.get("loop")
    assert main(["replay", str(trace)]) == 0, capsys.readouterr()
    assert "the lasso closes" in capsys.readouterr().out
    doc["loop"] = doc["loop"] + 1                 # the last state does not return there
    trace.write_text(json.dumps(doc))
    assert main(["replay", str(trace)]) == 4
    assert "does not close" in capsys.readouterr().err


def test_a_cycle_that_ends_the_wait_or_starves_an_agent_is_no_lasso():
    v = check_liveness(entry("scenario4").scenario(), ("no_livelock",))["no_livelock"]
    c = v.trace
    msg, why = lasso_violation(entry("scenario4").scenario(), "waits_end", c.states, c.steps,
                               c.loop)
    assert msg is None and "no wait of waits_end" in why, why
    msg, why = lasso_violation(entry("scenario4").scenario(), "deadlock_freedom", c.states,
                               c.steps, c.loop)
    assert msg is None and "liveness property" in why, why


def _mutual_rejection(locks: str) -> Scenario:
    spec = entry("mutual-rejection").scenario().spec
    return compile_scenario(replace(spec, options=replace(spec.options, locks=locks)))


def test_two_agents_rejecting_each_other_forever_is_a_livelock_of_per_mutex_locks():
    """mutual-rejection: each START-MACHINE wins one of PROMISE-M1 and M1, both are rejected,
    release and reformulate 2 s later, forever: a fair lasso (weak fairness per agent does not
    force the answers to interleave so that one goal wins both).  Atomic locks: one goal takes
    both mutexes, and the whole abstract graph has no such lasso."""
    v = check_liveness(_mutual_rejection("per-mutex"), ("no_livelock",))["no_livelock"]
    assert v.status == "violated" and v.trace.loop < len(v.trace.states) - 1, v
    cycle = {st.name for st in v.trace.steps[v.trace.loop:]}
    assert {"grant_lock", "reject_lock", "release_on_reject", "advance_time"} <= cycle, cycle
    assert not {"dispatch_goal", "complete_goal"} & cycle, cycle
    a = check_liveness(_mutual_rejection("atomic"), ("no_livelock",))["no_livelock"]
    assert a.status == "no counterexample up to depth" and "explored" in a.reason, a


def test_the_mutual_rejection_lasso_replays(tmp_path, capsys):
    trace = tmp_path / "mr.itf.json"
    assert main(["check", "mutual-rejection", "--property", "no_livelock",
                 "--trace", str(trace)]) == 1
    assert "LASSO" in capsys.readouterr().out
    assert main(["replay", str(trace)]) == 0
    assert "the lasso closes" in capsys.readouterr().out


# ------------------------------------------------------------------ xenonite-start-machine-waits
START_WAITS = "xenonite-start-machine-waits"
WALL_E, R2D2 = 0, 2


def _start_waits(locks: str | None = None, timeout: int | None = None) -> Scenario:
    """The catalogue entry (per-mutex locks, no pending timeout, as Xenonite Apr-2022), or with
    atomic locks (which cannot show the mutual rejection, so every livelock left is this one's:
    a 3,681-state graph against 13k) and/or a pending timeout."""
    scn = entry(START_WAITS).scenario()
    opts = {k: v for k, v in (("locks", locks), ("pending_timeout", timeout)) if v is not None}
    return scn.with_options(**opts) if opts else scn


def _filled(s: State) -> bool:
    return ("machine-in-state", ("MACHINE1", "FILLED")) in s.shared_facts


def _assert_the_start_machine_story(scn: Scenario, v) -> None:
    """WALL-E's START-MACHINE was formulated while MACHINE1 was FILLED and dispatched when it
    no longer was; through the whole cycle it waits at start-machine holding MACHINE1, and
    R2D2 is rejected on it (DELIVER-MACHINE1)."""
    states, steps, loop = v.trace.states, v.trace.steps, v.trace.loop
    start = next(i for i in scn.agent_slots[WALL_E]
                 if scn.slots[i].name.startswith("START-MACHINE-MACHINE1"))
    d = max(i for i, st in enumerate(steps[:loop + 1])
            if st.name == "dispatch_goal" and st.agent == WALL_E)
    f = max(i for i, st in enumerate(steps[:d]) if st.name in ("formulate_goals", "retry_next_child")
            and st.agent == WALL_E)
    assert states[d + 1].agents[WALL_E].goal.slot == start, steps[d]
    assert _filled(states[f]) and not _filled(states[d]), (states[f].now, states[d].now)
    for s in states[loop:]:
        g = s.agents[WALL_E].goal
        assert g.slot == start and g.mode == Mode.DISPATCHED and not g.running, s.now
        assert s.lock_owner("MACHINE1") == WALL_E and not _filled(s), s.now
    rejected = {scn.slots[states[i].agents[R2D2].goal.slot].family
                for i in range(loop, len(steps))
                if steps[i].name == "reject_goal" and steps[i].agent == R2D2}
    assert rejected == {"DELIVER"}, rejected


def test_a_start_machine_dispatched_on_a_machine_no_longer_filled_waits_forever():
    """Atomic locks (the cheap variant of the entry): waits_end, goals_finish and no_livelock
    are all violated by the same story; with a pending timeout of 30 s (the fix the simulation
    suggests) the whole abstract graph is explored and all three hold."""
    scn = _start_waits("atomic")
    got = check_liveness(scn, LIVE)
    assert {p: v.status for p, v in got.items()} == {p: "violated" for p in LIVE}, got
    assert "(start-machine MACHINE1) of START-MACHINE-MACHINE1(MACHINE1-INPUT)@WALL-E waits " \
           "forever" in got["waits_end"].reason, got["waits_end"].reason
    for p in ("waits_end", "no_livelock"):
        _assert_the_start_machine_story(scn, got[p])
    fixed = check_liveness(_start_waits("atomic", 30), LIVE)
    for p, v in fixed.items():
        assert v.status == "no counterexample up to depth" and "explored" in v.reason, (p, v)


@pytest.mark.slow   # two searches of the 13k-state graph: about 2 × 40 s of CPU
def test_the_start_machine_entry_on_the_command_line(tmp_path, capsys):
    """The entry as shipped (per-mutex locks): `check --property waits_end` finds the lasso,
    `replay` accepts its ITF trace; with `--pending-timeout 30` waits_end holds on the whole
    abstract graph."""
    trace = tmp_path / "w.itf.json"
    assert main(["check", START_WAITS, "--property", "waits_end", "--trace", str(trace)]) == 1
    assert "LASSO: the last state returns to state" in capsys.readouterr().out
    assert main(["replay", str(trace)]) == 0
    assert "the lasso closes" in capsys.readouterr().out
    scn, doc = _start_waits(), read_itf(trace)
    steps = [step_from_itf(scn, rec["action_taken"], f"states[{i}]")
             for i, rec in enumerate(doc["states"][1:], start=1)]
    rep = replay(scn, steps)
    assert rep.mismatch is None, rep.mismatch
    lasso = Counterexample("waits_end", rep.steps, rep.states, doc["#meta"]["violation"],
                           doc["loop"])
    _assert_the_start_machine_story(scn, SimpleNamespace(trace=lasso))
    assert main(["check", START_WAITS, "--property", "waits_end", "--property", "goals_finish",
                 "--pending-timeout", "30"]) == 0
    out = capsys.readouterr().out
    assert out.count("no counterexample up to depth") == 2, out
