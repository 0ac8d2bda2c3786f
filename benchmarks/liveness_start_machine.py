"""The START-MACHINE wait on cut-downs of Xenonite (files/xenonite-one-machine.cx): the
catalogue entry xenonite-start-machine-waits and the smaller and larger variants tried, each
with and without the fix (a pending timeout), every liveness property by the explicit search.

    python benchmarks/liveness_start_machine.py [VARIANT...]     # default: all of them
"""
from __future__ import annotations

import sys
import time

from promisecheck.model.scenario import compile_scenario
from promisecheck.proofs.lasso import check_liveness
from promisecheck.scenarios.catalogue import files_dir
from promisecheck.scenarios.loader import load

LIVE = ("goals_finish", "waits_end", "no_livelock")
ENTRY = {"robot-names": ("WALL-E", "EVE", "R2D2"), "empty-carriers": ("EVE",),
         "regolith-carriers": ("R2D2",)}
VARIANTS: dict[str, tuple[dict, bool, dict]] = {
    # name: (file parameters, promises (Xenonite's lookaheads), options)
    "entry": (ENTRY, True, {}),
    "entry-timeout30": (ENTRY, True, {"pending_timeout": 30}),
    "entry-atomic": (ENTRY, True, {"locks": "atomic"}),
    "entry-atomic-timeout30": (ENTRY, True, {"locks": "atomic", "pending_timeout": 30}),
    "entry-no-promises": (ENTRY, False, {}),
    "2r-starter-cleaner": ({"robot-names": ("WALL-E", "EVE"), "empty-carriers": ("EVE",),
                            "regolith-carriers": ()}, True, {}),
    "2r-starter-cleaner-no-promises": ({"robot-names": ("WALL-E", "EVE"),
                                        "empty-carriers": ("EVE",), "regolith-carriers": ()},
                                       False, {}),
    "2r-deliverer-cleaner": ({"robot-names": ("WALL-E", "EVE"), "empty-carriers": ("EVE",),
                              "regolith-carriers": ("WALL-E",)}, True, {}),
    "2r-deliverer-cleaner-atomic": ({"robot-names": ("WALL-E", "EVE"),
                                     "empty-carriers": ("EVE",),
                                     "regolith-carriers": ("WALL-E",)}, True,
                                    {"locks": "atomic"}),
}


def run(name: str) -> None:
    params, promises, options = VARIANTS[name]
    spec = load(f"{files_dir()}/xenonite-one-machine.cx", params, promises=promises).spec
    scn = compile_scenario(spec)
    if options:
        scn = scn.with_options(**options)
    t0 = time.monotonic()
    out = check_liveness(scn, LIVE, max_states=400_000)
    print(f"== {name}: {time.monotonic() - t0:.1f} s")
    for p, v in out.items():
        if v.trace is None:
            print(f"  {p}: {v.status}: {v.reason}")
            continue
        c = v.trace
        shape = "stutter (nothing enabled)" if c.loop == len(c.states) - 1 else \
            f"cycle of {len(c.steps) - c.loop} steps: " + \
            ", ".join(sorted({st.name for st in c.steps[c.loop:]}))
        print(f"  {p}: {v.status}: {v.reason}; {len(c.steps)} steps, {shape}")


if __name__ == "__main__":
    for n in sys.argv[1:] or VARIANTS:
        run(n)
