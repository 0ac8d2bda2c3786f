"""Options.latency (docs/semantics.md): lock answers, plans and the replication of promises
arrive 0..latency seconds late, in the executive and the encoding alike.  Latency 0 is the
executive as it was; with latency > 0 a late answer may arrive in any second of its window
and never after it, and what a promise can be kept by changes with it."""
from __future__ import annotations

import pytest

from promisecheck.cli.main import main
from promisecheck.cli.scenario_files import starter_text
from promisecheck.encodings.layout import max_jump, widths_for
from promisecheck.encodings.transition import Encoding
from promisecheck.model.errors import InputError
from promisecheck.model.executive import apply_step, enabled_steps, initial_state, successors
from promisecheck.model.scenario import Options, Scenario, compile_scenario
from promisecheck.model.simulate import simulate
from promisecheck.model.state import Mode, State, Step
from promisecheck.model.steps import LATENT_STEPS, STEP_NAMES
from promisecheck.proofs import bmc
from promisecheck.proofs.explicit import check_explicit
from promisecheck.proofs.parameters import apply_params, parameter_names
from promisecheck.proofs.verdict import HOLDS_TO_DEPTH, PROVED, VIOLATED
from promisecheck.scenarios.catalogue import Mini, entry, mini_spec
from promisecheck.scenarios.loader import load
from promisecheck.testing.agree import z3_successors

WALLE = 0
ONLY_LATE = ("expand_goal", "share_promises")
"""The rows that exist only for latency > 0 (grant/reject_lock are latent but always used)."""


def _mini(latency: int, **knobs: object) -> Scenario:
    return compile_scenario(mini_spec("latency", Mini(options=Options(latency=latency), **knobs)))


def test_the_latent_rows_are_the_answers():
    assert set(LATENT_STEPS) == {"expand_goal", "grant_lock", "reject_lock", "share_promises"}
    assert set(ONLY_LATE) <= set(STEP_NAMES), STEP_NAMES


@pytest.mark.parametrize("name", ["scenario3", "scenario4", "mutual-rejection", "promise-late"])
def test_latency_zero_asks_for_nothing(name: str) -> None:
    """With latency 0 (the default) nothing is ever outstanding: no goal records a request
    time, and the steps that exist only for latency > 0 never occur."""
    scn = entry(name).scenario()
    assert scn.options.latency == 0
    for seed in range(6):
        run = simulate(scn, seed, scheduler="random", max_steps=200)
        used = {st.name for st in run.steps}
        assert not used & set(ONLY_LATE), (name, seed, used & set(ONLY_LATE))
        asked = [s.now for s in run.states for ag in s.agents
                 if ag.goal is not None and ag.goal.asked_at != -1]
        assert asked == [], (name, seed, asked[:3])


@pytest.mark.parametrize("bad", [-1, True, 1.5])
def test_a_latency_that_is_not_whole_seconds_is_refused(bad: object) -> None:
    with pytest.raises(InputError, match="latency must be a whole number of seconds >= 0"):
        _mini(bad)  # type: ignore[arg-type]


def test_the_scenario_file_and_the_command_line_set_it(tmp_path, capsys) -> None:
    text, domain = starter_text("mine-domain.pddl")
    assert "(pending-timeout 30)" in text
    (tmp_path / "mine.cx").write_text(text.replace("(pending-timeout 30)", "(latency 2)"))
    (tmp_path / "mine-domain.pddl").write_text(domain)
    assert load(str(tmp_path / "mine.cx")).spec.options.latency == 2
    assert main(["simulate", "scenario3", "--latency", "-1"]) == 3   # bad input
    assert "--latency: expected an integer 0 or more" in capsys.readouterr().err
    assert main(["simulate", "scenario3", "--latency", "1", "--json"]) == 0
    out = capsys.readouterr().out
    assert '"status": "completed"' in out, out[-400:]


def test_check_says_the_latency_and_finds_the_earlier_violation(capsys) -> None:
    """promise-late at latency 1: R2D2 does not see WALL-E's promise before it is
    replicated, so time may pass its valid-at after ten steps (at latency 0 at depth 13: R2D2
    reacts to the promise in the second it appears, with urgent steps, before time moves)."""
    code = main(["check", "promise-late", "--latency", "1", "--property", "promises_kept",
                 "--depth", "10"])
    out = capsys.readouterr().out
    assert code == 1 and "latency 1 s)" in out and "violated at depth 10" in out, (code, out)


def test_sweeps_vary_it() -> None:
    spec = entry("scenario4").scenario().spec
    assert "latency" in parameter_names(spec, xenonite=False)
    assert apply_params(spec, {"latency": 3}).options.latency == 3


# ============================================================================ the window
def _take(scn: Scenario, s: State, name: str, agent: int | None = WALLE) -> State:
    """Apply the one enabled step of `name` (by `agent`)."""
    steps = [st for st in enabled_steps(scn, s) if st.name == name and st.agent == agent]
    assert len(steps) == 1, (name, [st.label() for st in enabled_steps(scn, s)])
    return apply_step(scn, s, steps[0])


def _advance(scn: Scenario, s: State) -> State:
    return _take(scn, s, "advance_time", None)


def _agree(enc: Encoding, s: State) -> None:
    got, want = z3_successors(enc, s), set(successors(enc.scn, s))
    assert got == want, (s.now, sorted(x.label() for x, _ in got ^ want))


def test_a_late_answer_arrives_in_any_second_of_its_window_and_never_after() -> None:
    """Latency 2, WALL-E's StartMachine: its plan, asked at 0, may arrive at 0, 1 or 2; taking
    it at 2, its two lock answers (PROMISE-M1, M1), asked at 2, may arrive at 2, 3 or 4, time
    ticking one second at a time while they are outstanding, and at 4 time stands until they
    are in.  The encoding has exactly the executive's successors in every one of these
    states."""
    scn = _mini(2)
    enc = Encoding(scn)
    s = _take(scn, initial_state(scn), "formulate_goals")
    assert s.agents[WALLE].goal.mode == Mode.SELECTED and s.agents[WALLE].goal.asked_at == 0
    for now in (0, 1):
        assert s.now == now and "expand_goal" in {st.name for st in enabled_steps(scn, s)}
        _agree(enc, s)
        s = _advance(scn, s)
    assert s.now == 2 and "advance_time" not in {st.name for st in enabled_steps(scn, s)}
    _agree(enc, s)
    s = _take(scn, s, "expand_goal")
    s = _take(scn, s, "request_locks")
    assert s.agents[WALLE].goal.asked_at == 2 and len(s.agents[WALLE].goal.pending) == 2
    for now in (2, 3):
        names = [st.name for st in enabled_steps(scn, s)]
        assert s.now == now and "grant_lock" in names and "advance_time" in names, names
        _agree(enc, s)
        s = _advance(scn, s)
    assert s.now == 4
    names = [st.name for st in enabled_steps(scn, s)]
    assert "advance_time" not in names and names.count("grant_lock") == 2, names
    _agree(enc, s)
    s = apply_step(scn, s, Step("grant_lock", WALLE, (("resource", "M1"),)))
    assert s.agents[WALLE].goal.asked_at == 2, "one answer is still outstanding"
    s = apply_step(scn, s, next(st for st in enabled_steps(scn, s) if st.name == "grant_lock"))
    assert s.agents[WALLE].goal.asked_at == -1 and not s.agents[WALLE].goal.pending
    s = _take(scn, s, "dispatch_goal")
    assert s.agents[WALLE].goal.asked_at == 4, "its READY promise is being replicated"
    _agree(enc, s)


def test_another_agent_sees_a_promise_only_once_it_is_replicated() -> None:
    """scenario3 with latency 1: R2D2 can formulate CleanMachine from WALL-E's READY promise
    only after share_promises, not in the second WALL-E dispatched without it."""
    scn = _mini(1)
    s = _take(scn, initial_state(scn), "formulate_goals")
    s = _take(scn, s, "expand_goal")
    s = _take(scn, s, "request_locks")
    while s.agents[WALLE].goal.pending:
        s = apply_step(scn, s, next(st for st in enabled_steps(scn, s) if st.name == "grant_lock"))
    s = _take(scn, s, "dispatch_goal")
    r2d2 = {st.name for st in enabled_steps(scn, s) if st.agent == 1}
    assert "formulate_goals" not in r2d2, r2d2
    s = apply_step(scn, s, Step("share_promises", WALLE))
    r2d2 = {st.name for st in enabled_steps(scn, s) if st.agent == 1}
    assert "formulate_goals" in r2d2, r2d2


# ============================================================================ a verdict
@pytest.mark.parametrize("latency", [0, 1])
def test_latency_moves_the_promise_offset_that_is_kept(latency: int) -> None:
    """StartMachine promises READY at formulation + offset (cx anchors at formulation);
    start-machine takes 4 s, so READY holds 5 s after the action starts.  At latency δ the
    start can come 2δ late: the plan δ after formulation, then the two lock answers δ after
    the request; no other wait is on WALL-E's path (R2D2 only depends on the promise).  So
    promises_kept holds with offset 5 + 2δ and is violated with 4 + 2δ: at latency 0 the
    catalogue's bound (offset 5) holds, at latency 1 it breaks, and only offset 7 is kept.
    BFS decides both (holding: to depth 24, or proved when it exhausts the states); at
    latency 1 BMC gives the violation at the same minimal depth."""
    kept, broken = 5 + 2 * latency, 4 + 2 * latency
    ok = check_explicit(_mini(latency, ready_offset=kept), ("promises_kept",), depth=24)[0]
    assert ok.status in (HOLDS_TO_DEPTH, PROVED), ok.describe()
    bad = check_explicit(_mini(latency, ready_offset=broken), ("promises_kept",), depth=24)[0]
    assert bad.status == VIOLATED, bad.describe()
    if latency:
        at_5 = check_explicit(_mini(latency, ready_offset=5), ("promises_kept",), depth=24)[0]
        assert at_5.status == VIOLATED, at_5.describe()
        late = {st.name for st in bad.trace.steps} & set(ONLY_LATE)
        assert late, [st.name for st in bad.trace.steps]
        b = bmc.bmc(_mini(latency, ready_offset=broken), ("promises_kept",), bad.depth)
        assert b["promises_kept"].status == VIOLATED and b["promises_kept"].depth == bad.depth, (
            b["promises_kept"].describe(), bad.depth)


# ============================================================================ widths
def test_times_hold_the_latest_deadline() -> None:
    """asked + latency is a sum the transition computes: the time width holds it above the
    horizon, so a deadline never wraps (widths_for adds the latency to its constants)."""
    scn = _mini(65535)
    w = widths_for(scn, 10)
    assert w.none_time > 10 + 65535 + max_jump(scn), (w.time, w.none_time)
    assert widths_for(_mini(0), 10).time < w.time


@pytest.mark.parametrize("latency", [1, 255, 256, 65535, 65536])
def test_bmc_agrees_with_bfs_near_each_power_of_two(latency: int) -> None:
    """Deadlock freedom and promises_kept, depth 8, latencies around the powers of two."""
    scn = _mini(latency)
    props = ("deadlock_freedom", "promises_kept")
    got = bmc.bmc(scn, props, 8)
    want = {v.property: v for v in check_explicit(scn, props, 8)}
    for p in props:
        outcome = lambda v: ("violated" if v.status == VIOLATED else "not violated", v.depth)  # noqa: E731
        assert outcome(got[p]) == outcome(want[p]), (latency, p, got[p].describe(),
                                                     want[p].describe())
