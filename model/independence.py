"""Which executive steps commute: read and write sets of a step in a state, for partial-order
reduction (proofs/por.py, `check --engine bfs --reduction sleep`).

Two steps x, y enabled in a state s are *independent in s* when, from s, x does not disable y
(nor y x) and both orders end in the same state: apply(apply(s, x), y) = apply(apply(s, y), x).
`independent` claims that only when it can see it from footprints, conservatively:

- both are steps of two different agents (a global step, end_scenario or advance_time, reads
  or writes everything: it is dependent with every step);
- neither writes a component the other reads or writes (`footprint`; the components are an
  agent's promise-visible record, the rest of its record, its local facts, one lock per
  resource, one shared fact per atom, and the delayed-effect timers);
- neither disturbs the `achieved` history monitor (`executive.note_achieved`, which runs after
  every step, for every agent, on the state *before* the step): a step that may make a
  promise's literal come into effect, or a goal start promising, makes the monitor of the
  *next* step, whoever takes it, record something, so it is dependent with every step
  (`disturbs_monitor`).

A step's reads also cover what the step claims of properties/claims.py read when they judge
it (complete_goal: the facts of its goal's promises, which promises_kept looks up), so a
step claim judges a step alike before and after a step independent of it.

Within one second every discrete step keeps `now`, and only global steps change it or `ended`,
so neither is a component here.  tests/test_por.py checks the claim itself: for every pair of
steps `independent` accepts, in reached states of the catalogue and of random scenarios, both
orders are enabled and end in the same state.
"""
from __future__ import annotations

from promisecheck.model.executive import next_action, view
from promisecheck.model.formula import atoms
from promisecheck.model.scenario import Scenario, promise_token
from promisecheck.model.state import State, Step

Component = tuple
ALL_FACTS: Component = ("facts", "*")
"""A read of every shared fact (a formulation reads whole formulas over the agent's view)."""

GLOBAL_STEPS = frozenset({"end_scenario", "advance_time"})
_FORMULATING = frozenset({"formulate_goals", "retry_next_child", "expand_goal"})


def footprint(scn: Scenario, s: State, st: Step) -> tuple[frozenset, frozenset] | None:
    """(reads, writes) of an enabled agent step `st` in `s`; None for a global step (which
    touches everything).  Reads include the guard's and the effect's; an agent's own record is
    read by every step of it (steps of one agent are never independent anyway)."""
    if st.name in GLOBAL_STEPS or st.agent is None:
        return None
    a = st.agent
    pv, priv, local = ("pv", a), ("priv", a), ("local", a)
    g = s.agents[a].goal
    late = scn.options.latency > 0
    reads: set = {pv, priv, local}
    writes: set = set()
    name = st.name
    if name in _FORMULATING:
        # passes_formulation / select_goal / choose_plan / til_breaks: the agent's view and
        # every promise (every agent's promise-visible record)
        reads |= {("pv", b) for b in range(len(s.agents))} | {ALL_FACTS}
        writes |= {pv, priv}
    elif name in ("request_locks", "reject_goal"):
        reads |= {("lock", r) for r in g.required}
        writes |= {pv, priv} if name == "reject_goal" or late else {priv}
        if name == "request_locks" and scn.options.locks == "atomic":
            writes |= {("lock", r) for r in g.required}
    elif name in ("grant_lock", "reject_lock"):
        r = st.arg("resource")
        reads.add(("lock", r))
        writes.add(priv)
        if name == "grant_lock":
            writes.add(("lock", r))
        if late:
            writes.add(pv)
    elif name in ("release_on_reject", "dispatch_goal", "retract_goal"):
        writes |= {pv, priv} | {("lock", r) for r in g.acquired}
    elif name in ("share_promises", "fail_action", "complete_goal", "reformulate_maintain",
                  "stall_agent"):
        writes |= {pv, priv}
        if name == "complete_goal":
            # not the step's own reads but its step claims' (promises_kept judges the
            # withdrawn promises' literals in the agent's view): a step claim must read only
            # what its step reads, so that it judges a pruned edge as the explored one
            reads |= {("fact", t.atom) for t in scn.slots[g.slot].promises}
    elif name == "acquire_delayed":
        r = st.arg("resource")
        reads.add(("lock", r))
        writes |= {priv, ("lock", r), ("lock", promise_token(r))}
    elif name in ("start_action", "timeout_action"):
        act = next_action(scn, g)          # enabled: the goal is dispatched, not running
        reads |= {("fact", x) for x in atoms(act.condition)}
        writes |= {priv} if name == "start_action" else {pv, priv}
    elif name == "finish_action":
        act = next_action(scn, g)
        shared = scn.shared_preds
        writes |= {priv} | {("fact", x) for x in act.adds | act.deletes if x[0] in shared}
        if any(x[0] not in shared for x in act.adds | act.deletes):
            writes.add(local)
        if act.timer_effects:
            writes.add(("timers",))
    else:
        return None          # a step this table does not know: dependent with everything
    return frozenset(reads), frozenset(writes)


_PROMISE_ATOMS: dict[int, tuple[Scenario, frozenset]] = {}


def _promise_atoms(scn: Scenario) -> frozenset:
    """Every atom some promise template of the scenario is about (cached per scenario)."""
    hit = _PROMISE_ATOMS.get(id(scn))
    if hit is None or hit[0] is not scn:
        hit = (scn, frozenset(t.atom for sl in scn.slots for t in sl.promises))
        if len(_PROMISE_ATOMS) > 64:
            _PROMISE_ATOMS.clear()
        _PROMISE_ATOMS[id(scn)] = hit
    return hit[1]


def disturbs_monitor(scn: Scenario, s: State, st: Step) -> bool:
    """The step may leave a promise whose literal is in effect and not yet recorded in its
    goal's `achieved` (so the monitor after the next step records it): it changes a fact some
    promise template is about, or it makes a goal with promise templates start promising
    (dispatch_goal; with the planted bug_promises_at_formulation also the commit)."""
    if not scn.options.use_promises:
        return False
    g = s.agents[st.agent].goal
    if st.name == "finish_action":
        act = next_action(scn, g)
        return bool((act.adds | act.deletes) & _promise_atoms(scn))
    if st.name == "dispatch_goal":
        return _dispatch_disturbs(scn, s, st.agent, g)
    if st.name in _FORMULATING and scn.options.bug_promises_at_formulation:
        slot = st.arg("goal") if st.name != "expand_goal" else g.slot
        return bool(scn.slots[slot].promises)
    return False


def _dispatch_disturbs(scn: Scenario, s: State, a: int, g) -> bool:
    """After dispatch_goal the goal's promises exist; the next step's monitor records a
    template when its literal is in effect in the agent's view (which the dispatch does not
    change), now ≤ valid-at and now > made = the anchor.  Under paper the anchor is the
    dispatch itself (now), so never; under cx it is the formulation time."""
    if scn.options.semantics != "cx" or s.now <= g.formulated_at:
        return False
    facts = view(scn, s, a)
    return any(t.offset > 0 and s.now <= g.formulated_at + t.offset
               and (t.atom in facts) != t.negated for t in scn.slots[g.slot].promises)


def conflict(fx: tuple[frozenset, frozenset], fy: tuple[frozenset, frozenset]) -> bool:
    """One writes what the other reads or writes (ALL_FACTS is read by any fact write)."""
    (rx, wx), (ry, wy) = fx, fy
    if wx & (ry | wy) or wy & rx:
        return True
    return ((ALL_FACTS in ry and any(c[0] == "fact" for c in wx))
            or (ALL_FACTS in rx and any(c[0] == "fact" for c in wy)))


StepInfo = tuple
"""(agent, footprint) of a step in a state; footprint None: dependent with every step."""


def step_info(scn: Scenario, s: State, st: Step) -> StepInfo:
    """What `independent` needs to know of one enabled step in `s`, computed once."""
    if st.agent is None or disturbs_monitor(scn, s, st):
        return (st.agent, None)
    return (st.agent, footprint(scn, s, st))


def independent_info(ix: StepInfo, iy: StepInfo) -> bool:
    """`independent` from the two steps' `step_info` in the same state."""
    return (ix[0] != iy[0] and ix[1] is not None and iy[1] is not None
            and not conflict(ix[1], iy[1]))


def independent(scn: Scenario, s: State, x: Step, y: Step) -> bool:
    """x and y, both enabled in s, commute from s (see the module docstring)."""
    if x.agent is None or y.agent is None or x.agent == y.agent:
        return False
    return independent_info(step_info(scn, s, x), step_info(scn, s, y))


__all__ = ["footprint", "independent", "step_info", "independent_info", "conflict",
           "disturbs_monitor", "GLOBAL_STEPS", "ALL_FACTS"]
