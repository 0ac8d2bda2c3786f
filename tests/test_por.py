"""The sleep-set reduction of the explicit engine (proofs/por.py) against the full search.

(a) The independence relation itself (model/independence.py): for every pair of steps it calls
    independent in a reached state, both orders are enabled and end in the same state, and
    every step claim judges the step alike before and after the other one.
(b) The reduced search reaches exactly the full search's states, each at the same depth, with
    no more transitions, on the catalogue, Xenonite 2 × 1 and random scenarios.
(c) Every property gets the same verdict at the same depth; every violation replays on the
    executive and its concrete check sees it.
(d) A planted bug in the independence relation (two dependent steps called independent) is
    caught by (a) and by (b)/(c).
"""
from __future__ import annotations

from contextlib import contextmanager
from typing import Iterator

import pytest
from hypothesis import HealthCheck, Phase, find, given, settings
from hypothesis import strategies as st

from promisecheck.cli.main import main
from promisecheck.model import independence
from promisecheck.model.errors import IllegalStep
from promisecheck.model.executive import apply_step, enabled_steps
from promisecheck.model.scenario import Scenario
from promisecheck.proofs.explicit import check_explicit, explore
from promisecheck.proofs.trace import replay
from promisecheck.proofs.verdict import VIOLATED
from promisecheck.properties.claims import PROPERTIES, check_run, claim_kinds, violation_at
from promisecheck.scenarios.catalogue import CATALOGUE, entry
from promisecheck.scenarios.xenonite import xenonite
from promisecheck.testing.strategies import Reached, reachable_states, scenarios

STEP_CLAIMED = tuple(p for p in PROPERTIES if "step" in claim_kinds(p))
DIAMOND_RUNS = (("scenario2", 12), ("scenario4", 12), ("bug-take-delayed-resource", 14),
                ("bug-promises-at-formulation", 10), ("mutual-rejection", 12),
                ("promise-consumed-early", 14))


def examples(n: int) -> settings:
    return settings(max_examples=n, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


# ============================================================================ checks
def diamond_violation(scn: Scenario, s, x, y) -> str | None:
    """Why x and y, called independent in s, do not commute (or are judged differently by a
    step claim); None when they do."""
    try:
        sx, sy = apply_step(scn, s, x), apply_step(scn, s, y)
        xy, yx = apply_step(scn, sx, y), apply_step(scn, sy, x)
    except IllegalStep as exc:
        return f"{x.label()} / {y.label()} at t={s.now}: one disables the other ({exc})"
    if xy != yx:
        return f"{x.label()} / {y.label()} at t={s.now}: the two orders end in different states"
    for name in STEP_CLAIMED:
        before = violation_at(scn, name, "step", [s, sx], [x], 0)
        after = violation_at(scn, name, "step", [sy, yx], [x], 0)
        if (before is None) != (after is None):
            return f"{x.label()} / {y.label()}: {name} judges {x.label()} differently after {y.label()}"
    return None


def first_diamond_violation(scn: Scenario, states) -> str | None:
    """Over `states`, the first pair `independent` accepts that does not commute."""
    for s in states:
        steps = enabled_steps(scn, s)
        for i, x in enumerate(steps):
            for y in steps[i + 1:]:
                if independence.independent(scn, s, x, y):
                    why = diamond_violation(scn, s, x, y) or diamond_violation(scn, s, y, x)
                    if why:
                        return why
    return None


def count_independent(scn: Scenario, states) -> int:
    n = 0
    for s in states:
        steps = enabled_steps(scn, s)
        n += sum(independence.independent(scn, s, x, y) for i, x in enumerate(steps)
                 for y in steps[i + 1:])
    return n


def search_disagreement(scn: Scenario, depth: int) -> str | None:
    """Where the reduced search differs from the full one: states or their depths, more
    transitions, a verdict or its depth; None when they agree."""
    full, red = explore(scn, depth), explore(scn, depth, reduction="sleep")
    if (full.status, full.counts) != (red.status, red.counts):
        return f"counts {full.counts} (full) vs {red.counts} (sleep)"
    depths = dict(full.graph.nodes(data="depth"))
    if depths != dict(red.graph.nodes(data="depth")):
        return "the same numbers of states, but not the same states at the same depths"
    if red.transitions > full.transitions:
        return f"{red.transitions} transitions reduced vs {full.transitions} full"
    want = {v.property: v for v in check_explicit(scn, PROPERTIES, depth)}
    for v in check_explicit(scn, PROPERTIES, depth, reduction="sleep"):
        w = want[v.property]
        if (v.status, v.depth) != (w.status, w.depth):
            return f"{v.property}: {v.describe()} (sleep) vs {w.describe()} (full)"
        if v.status == VIOLATED:
            why = replay_failure(scn, v)
            if why:
                return why
    return None


def replay_failure(scn: Scenario, v) -> str | None:
    """Independently of the engine's own replay: the trace runs on the executive, reaches its
    states, is as long as its depth and the concrete check sees the violation at its end."""
    run = replay(scn, v.trace.steps)
    if run.mismatch is not None or run.states != v.trace.states:
        return f"{v.property}: the trace does not replay ({run.mismatch})"
    if len(v.trace.steps) != v.depth:
        return f"{v.property}: {len(v.trace.steps)} steps for depth {v.depth}"
    if check_run(scn, run.states, run.steps, (v.property,))[v.property] is None:
        return f"{v.property}: the concrete check does not see the violation"
    return None


# ============================================================================ (a) independence
@pytest.mark.parametrize(("name", "depth"), DIAMOND_RUNS)
def test_independent_steps_commute_on_the_catalogue(name: str, depth: int) -> None:
    scn = entry(name).scenario()
    states = list(explore(scn, depth).graph.nodes)
    assert count_independent(scn, states) > 0, name      # the check is not vacuous
    assert first_diamond_violation(scn, states) is None


def test_independent_steps_commute_on_xenonite() -> None:
    scn = xenonite(robots=2, containers=1)
    states = list(explore(scn, 18).graph.nodes)
    assert count_independent(scn, states) > 100, len(states)
    assert first_diamond_violation(scn, states) is None


@examples(25)
@given(reachable_states(st.one_of(scenarios(max_goal_classes=3),
                                  scenarios(handover=True, max_goal_classes=3)), max_steps=20))
def test_independent_steps_commute_on_random_scenarios(reached: Reached) -> None:
    scn = reached.scn
    states = [s for _, s in reached.path]
    assert first_diamond_violation(scn, states) is None


@pytest.mark.slow
@examples(200)
@given(reachable_states(st.one_of(scenarios(), scenarios(handover=True)), max_steps=40))
def test_independent_steps_commute_on_random_scenarios_full_size(reached: Reached) -> None:
    assert first_diamond_violation(reached.scn, [s for _, s in reached.path]) is None


def test_global_and_same_agent_steps_are_dependent() -> None:
    scn = entry("scenario4").scenario()
    for s in explore(scn, 10).graph.nodes:
        steps = enabled_steps(scn, s)
        for x in steps:
            for y in steps:
                if x.agent is None or x.agent == y.agent:
                    assert not independence.independent(scn, s, x, y), (x, y)


# ============================================================================ (b, c) searches
@pytest.mark.parametrize("e", CATALOGUE, ids=lambda e: e.name)
def test_reduced_search_agrees_on_the_catalogue(e) -> None:
    """At the entry's own depth (capped at 16: the default profile)."""
    assert search_disagreement(e.scenario(), min(e.depth, 16)) is None


@pytest.mark.slow
@pytest.mark.parametrize("e", CATALOGUE, ids=lambda e: e.name)
def test_reduced_search_agrees_on_the_catalogue_at_full_depth(e) -> None:
    assert search_disagreement(e.scenario(), e.depth) is None


def test_reduced_search_prunes_and_agrees_on_xenonite() -> None:
    scn = xenonite(robots=2, containers=1)
    full, red = explore(scn, 20), explore(scn, 20, reduction="sleep")
    assert red.pruned > 0 and red.transitions + red.pruned == full.transitions, (
        red.transitions, red.pruned, full.transitions)
    assert search_disagreement(scn, 20) is None


def test_violations_are_found_at_the_same_depth_and_replay() -> None:
    """The planted bugs, at their entries' depths: violated by both, equally deep."""
    for e in CATALOGUE:
        if e.planted not in PROPERTIES:   # none, or a liveness property (waits_end)
            continue
        scn = e.scenario()
        v = check_explicit(scn, (e.planted,), e.depth, reduction="sleep")[0]
        w = check_explicit(scn, (e.planted,), e.depth)[0]
        assert v.status == VIOLATED and (v.depth, len(v.trace.steps)) == (w.depth, w.depth), (
            e.name, v.describe(), w.describe())
        assert replay_failure(scn, v) is None, e.name


@examples(20)
@given(scn=st.one_of(scenarios(max_goal_classes=3), scenarios(handover=True, max_goal_classes=3)),
       depth=st.sampled_from(range(3, 9)))
def test_reduced_search_agrees_on_random_scenarios(scn: Scenario, depth: int) -> None:
    assert search_disagreement(scn, depth) is None


@pytest.mark.slow
@examples(80)
@given(scn=st.one_of(scenarios(), scenarios(handover=True)), depth=st.sampled_from(range(4, 12)))
def test_reduced_search_agrees_on_random_scenarios_full_size(scn: Scenario, depth: int) -> None:
    assert search_disagreement(scn, depth) is None


# ============================================================================ (d) planted bugs
@contextmanager
def planted(monkeypatch: pytest.MonkeyPatch, bug: str) -> Iterator[None]:
    """Two kinds of dependent steps called independent: steps that compete for one lock
    ("locks": lock components dropped from every footprint), or a step that brings a promised
    literal into effect ("monitor": the achieved history ignored)."""
    if bug == "locks":
        real = independence.footprint

        def no_locks(scn, s, step):
            got = real(scn, s, step)
            if got is None:
                return None
            return tuple(frozenset(c for c in part if c[0] != "lock") for part in got)
        monkeypatch.setattr(independence, "footprint", no_locks)
    else:
        monkeypatch.setattr(independence, "disturbs_monitor", lambda scn, s, step: False)
    yield
    monkeypatch.undo()


def test_a_planted_lock_independence_bug_is_caught(monkeypatch: pytest.MonkeyPatch) -> None:
    """Steps that compete for one lock called independent: the commuting check fails on the
    catalogue, and the reduced search disagrees with the full one on some entry."""
    cases = [(entry(n).scenario(), d) for n, d in DIAMOND_RUNS]
    with planted(monkeypatch, "locks"):
        diamonds = [first_diamond_violation(scn, list(explore(scn, d).graph.nodes)) for scn, d in cases]
        searches = [search_disagreement(scn, d) for scn, d in cases]
    assert any(diamonds), "no pair of steps found that does not commute"
    assert any(searches), "the reduced search agrees with the full one everywhere"
    for scn, d in cases[:2]:            # and without the bug, both checks pass again
        assert first_diamond_violation(scn, list(explore(scn, d).graph.nodes)) is None
        assert search_disagreement(scn, d) is None


@pytest.mark.slow
def test_a_planted_monitor_independence_bug_is_caught(monkeypatch: pytest.MonkeyPatch) -> None:
    """The achieved monitor ignored: on the catalogue and Xenonite no promised literal comes
    into effect while another agent has a step in the same second, so the bug is invisible
    there; a derandomized search of random scenarios finds a pair that does not commute
    (about 40 s here)."""
    search = settings(phases=[Phase.generate], max_examples=3000, database=None,
                      derandomize=True, deadline=None, suppress_health_check=list(HealthCheck))
    walks = reachable_states(st.one_of(scenarios(max_goal_classes=3),
                                       scenarios(handover=True, max_goal_classes=3)), max_steps=30)
    with planted(monkeypatch, "monitor"):
        found = find(walks, lambda r: first_diamond_violation(r.scn, [s for _, s in r.path])
                     is not None, settings=search)
        why = first_diamond_violation(found.scn, [s for _, s in found.path])
    assert why is not None and "different states" in why, why
    assert first_diamond_violation(found.scn, [s for _, s in found.path]) is None


# ============================================================================ command line
def test_cli_reduction_gives_the_full_searchs_table(capsys: pytest.CaptureFixture[str]) -> None:
    args = ["check", "scenario4", "--engine", "bfs", "--depth", "12"]
    assert main(args) == 1
    full = capsys.readouterr().out.splitlines()
    assert main(args + ["--reduction", "sleep"]) == 1
    red = capsys.readouterr().out.splitlines()
    assert "reduction sleep" in red[1] and "reduction" not in full[1], (full[1], red[1])
    assert red[2:] == full[2:]


@pytest.mark.parametrize("extra", (["--engine", "bmc"], ["--engine", "bfs", "--property", "waits_end"]))
def test_cli_refuses_the_reduction_where_it_is_not_sound(extra: list[str],
                                                          capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["check", "scenario3", "--depth", "4", "--reduction", "sleep", *extra]) == 3
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--reduction" in err[0] and err[0].startswith("promisecheck: error:"), err
