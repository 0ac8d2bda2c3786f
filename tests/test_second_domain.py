"""A second domain no one wrote for Xenonite: the print cell (files/examples/print-cell.cx).

LOADER's LOAD-PRINTER goal locks PRINTER and promises (printer-loaded PRINTER) 12 s after its
dispatch; FETCHER's PRINT-PART needs (printer-loaded PRINTER) and PRINTER too.  Its lookahead
(20 s) lets FETCHER formulate from the promise, so under the Apr-2022 CX it locks
PROMISE-PRINTER, PRINTER is delayed, and the handover is an `acquire_delayed` once LOADER's goal
releases PRINTER.  Its print-part action waits pending, with the 30 s pending timeout.

Expected verdicts, reasoned before running:
* Without failures every run ends (the part is printed at t = 20: LOADER moves 3 s (4 in the
  integer model) and loads 6 s, FETCHER prints 8 s).  One promise edge FETCHER → LOADER, so the
  promise graph is acyclic; the timeout (30 s) is longer than the promised wait (12 s), so it is
  sound; PRINTER has one holder at a time because FETCHER holds only PROMISE-PRINTER until the
  handover; the lifecycle is the CX's; LOADER's promise is kept (loaded at 11 ≤ 12 and stays
  loaded until FETCHER prints).  So all six hold, and the state space is tiny, so the explicit
  engine should *prove* them.
* With LOADER able to stall (failure injection), the five safety claims still hold — a stalled
  promiser breaks no lock and its goal never completes, so no promise is wrongly counted kept —
  but deadlock freedom fails: if LOADER stalls before the printer is loaded, FETCHER's pending
  action times out after 30 s and its goal fails; LOADER holds PRINTER forever, the end
  condition can never become true, and nothing is left to do.  (Honestly: my first guess, by
  analogy with the catalogue's scenario4, where deadlock freedom holds, was "holds"; the
  explicit engine found the deadlock at depth 15, t = 34, and the argument above was made
  after seeing it.  Why scenario4 does not deadlock the same way — explicit search finds no
  deadlock there up to depth 80 — was not investigated.)
"""
from __future__ import annotations

from importlib import resources

from promisecheck.model.scenario import Scenario, compile_scenario
from promisecheck.model.simulate import simulate, summary
from promisecheck.proofs.explicit import check_explicit
from promisecheck.properties.claims import PROPERTIES
from promisecheck.scenarios.loader import load

FILE = str(resources.files("promisecheck.scenarios") / "files" / "examples" / "print-cell.cx")


def print_cell(stall: bool = False) -> Scenario:
    return compile_scenario(load(FILE, {"loader-may-stall": "yes" if stall else "no"}).spec)


def test_the_handover_happens_in_a_simulated_run():
    scn = print_cell()
    run = simulate(scn, 0, scheduler="effects-first")
    names = [s.name for s in run.steps]
    got = (summary(run)["status"], run.makespan, names.count("acquire_delayed"),
           summary(run)["promise_based"])
    assert got == ("completed", 20, 1, 1), got
    assert "PROMISE-PRINTER" in scn.resources, scn.resources


def test_a_stalled_loader_makes_the_pending_print_time_out():
    """Some seed stalls LOADER before the printer is loaded: FETCHER's print-part times out."""
    scn = print_cell(stall=True)
    outcomes = set()
    for seed in range(40):
        names = [s.name for s in simulate(scn, seed, scheduler="random").steps]
        outcomes.add(("stall_agent" in names, "timeout_action" in names))
    assert (True, True) in outcomes, outcomes


def test_all_six_are_proved_without_failures():
    verdicts = {v.property: v.status for v in check_explicit(print_cell(), PROPERTIES, 60)}
    assert verdicts == {p: "proved" for p in PROPERTIES}, verdicts


def test_a_stalling_loader_deadlocks_the_cell():
    verdicts = {v.property: v for v in check_explicit(print_cell(stall=True), PROPERTIES, 60)}
    got = {p: v.status for p, v in verdicts.items()}
    want = {p: "proved" for p in PROPERTIES} | {"deadlock_freedom": "violated"}
    assert got == want, got
    trace = verdicts["deadlock_freedom"].trace
    names = [s.name for s in trace.steps]
    assert "stall_agent" in names and "timeout_action" in names, names
