"""The cone of influence (Encoding.monitors=False): the promises_achieved history variables are
left out of the transition when no property checked reads them.  BMC over the cone gives the
full encoding's verdicts at the same depths with replayed traces, the cone is exactly the
monitors (their updates are gone, nothing else), and a proof over the cone is re-checked on the
full system."""
from __future__ import annotations

import pytest
import z3

from promisecheck.encodings.layout import horizon_for_depth
from promisecheck.proofs.bmc import bmc, bmc_system
from promisecheck.proofs.certificate import check_certificate
from promisecheck.proofs.system import ScenarioSystem, without_achieved
from promisecheck.proofs.unbounded import prove
from promisecheck.properties.claims import PROPERTIES, needs_monitors
from promisecheck.scenarios.catalogue import entry

OUTSIDE = tuple(p for p in PROPERTIES if p != "promises_achieved")


def test_only_promises_achieved_needs_the_monitors():
    assert needs_monitors(("promises_achieved",)) and needs_monitors(PROPERTIES)
    assert needs_monitors(("lifecycle_legal", "promises_achieved[START-MACHINE:0]"))
    assert not needs_monitors(OUTSIDE) and not needs_monitors(("promises_kept[START-MACHINE]",))


@pytest.mark.parametrize("name,depth", [("bug-take-delayed-resource", 12),
                                        ("bug-reject-to-formulated", 7), ("scenario3", 8),
                                        ("promise-late", 14)])
def test_bmc_over_the_cone_gives_the_full_encodings_verdicts(name, depth):
    scn = entry(name).scenario()
    cone = bmc(scn, OUTSIDE, depth)
    full = bmc_system(ScenarioSystem(scn, horizon_for_depth(scn, depth)), OUTSIDE, depth)
    assert {p: (v.status, v.depth) for p, v in cone.items()} == {
        p: (v.status, v.depth) for p, v in full.items()}, name
    for v in cone.values():
        if v.status == "violated":   # replayed: the executive's own states, achieved included
            assert v.trace.states == full[v.property].trace.states or len(v.trace.steps) == v.depth


def test_the_cone_leaves_exactly_the_monitor_updates_free():
    """From the initial state, one step: over the cone some `ach` variable of state 1 can take
    either value; in the full encoding it cannot; every other variable of state 1 is
    determined by state 0 and the selector alike in both."""
    scn = entry("scenario3").scenario()
    full, cone = ScenarioSystem(scn), ScenarioSystem(scn, monitors=False)
    ach = [v for v in cone.vars_of(1) if str(v).startswith("ach")]
    assert ach
    free = []
    for system in (full, cone):
        s = z3.SolverFor("QF_BV")
        s.add(system.init(), system.trans(0))
        free.append(any(s.check(x) == z3.sat and s.check(z3.Not(x)) == z3.sat for x in ach))
    assert free == [False, True], free
    other = [(a, b) for a, b in zip(full.vars_of(1), cone.vars_of(1)) if not str(a).startswith("ach")]
    s = z3.SolverFor("QF_BV")
    rename = [(b, z3.FreshConst(b.sort())) for _, b in other]
    s.add(full.init(), full.trans(0), z3.substitute(cone.trans(0), *rename))
    s.add(z3.Or([a != r for (a, _), (_, r) in zip(other, rename)]))
    assert s.check() == z3.unsat


def test_a_proof_over_the_cone_is_rechecked_on_the_full_system():
    scn = entry("scenario3").scenario()
    v = prove(scn, ("resources_held_exclusively",), "kind", budget=120)["resources_held_exclusively"]
    assert v.status == "proved", v.describe()
    again = check_certificate(ScenarioSystem(scn), v.certificate.__class__(
        v.property, v.certificate.invariant, "test"))
    assert again.confirmed, again.checks


def test_replay_over_the_cone_ignores_only_the_achieved_history():
    scn = entry("promise-late").scenario()
    v = bmc(scn, ("promises_kept",), 14)["promises_kept"]
    assert v.status == "violated", v.describe()
    states = [without_achieved(s) for s in v.trace.states]
    cone = ScenarioSystem(scn, monitors=False)
    again = cone.confirm("promises_kept", "step", v.trace.steps, states)
    assert not isinstance(again, str), again
    assert again.states == v.trace.states        # the executive's states, achieved included
    full = ScenarioSystem(scn).confirm("promises_kept", "step", v.trace.steps, states)
    assert isinstance(full, str) or states == v.trace.states, full
    moved = list(states)
    moved[-1] = moved[0]          # a state that is not the replayed one is still refused
    assert isinstance(cone.confirm("promises_kept", "step", v.trace.steps, moved), str)
