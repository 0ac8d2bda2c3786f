"""Three standard ways of helping a BMC solver, each against plain BMC, side by side.

    python benchmarks/bmc_strengthening.py [--sizes 2x2] [--budget 60] [--repeats 3]
        [--variants plain,por,lemmas,below]
    python benchmarks/bmc_strengthening.py --paths 14 [--sizes 2x2]

Each variant adds constraints to the frames of proofs/bmc.py's unrolling; none removes a
reachable state at any depth, so the verdicts must stay those of plain BMC (a row says
whether the violations found agree):
- `plain`: BMC as `check --engine bmc` runs it (incremental QF_BV, all seven properties).
- `por`: peephole partial-order reduction (Wang et al., TACAS 2008): two steps of different
  agents, the lower-numbered agent's second, are excluded when they are independent and the
  second was already enabled before the first, so of two orders of commuting steps only one
  is unrolled. Every state is still reached at its own depth: sorting a path's adjacent
  commuting pairs by agent keeps its length and its last state. The table of independent
  step labels is *optimistic*: each label's footprint (model/independence.py) is the union
  over the states the explicit search reaches in 30 levels, not over every state, so it may
  exclude more than a sound table would. It measures the most such a constraint could give.
- `lemmas`: the invariants Houdini proves inductive (proofs/lemmas.py: type invariant, lock
  table, goal modes) asserted in every frame; Houdini's seconds are reported apart and are
  not in the BMC clock.
- `below`: each property's claim asserted in every frame below the current depth, for the
  properties still open there (BMC has shown them unsat there, so the constraint is implied).

`--paths K` instead counts, over the executive, the paths of each length up to K from the
initial state, with and without the peephole rule (each state's own footprints, the sound
relation of model/independence.py), and the states each reaches per depth.

One process per run, the variants interleaved over --repeats, medians: the depth BMC has
finished within the budget and the seconds it took (BMC's own progress reports), and the
seconds at which each depth was done.  Transition 0 is built before the clock starts, in
every variant (Houdini needs it); its seconds are reported as "build".
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys

CHILD = r"""
import json, sys, time
import z3
from promisecheck.encodings.layout import horizon_for_depth
from promisecheck.encodings.transition import ARG_FIELD
from promisecheck.model.independence import conflict, step_info
from promisecheck.model.steps import BY_NAME
from promisecheck.proofs.bmc import bmc_system
from promisecheck.proofs.certificate import shift
from promisecheck.proofs.lemmas import candidates, goal_modes, houdini
from promisecheck.proofs.system import ScenarioSystem
from promisecheck.properties.claims import PROPERTIES
from promisecheck.scenarios.xenonite import xenonite

r, c, budget, variant = int(sys.argv[1]), int(sys.argv[2]), float(sys.argv[3]), sys.argv[4]
scn = xenonite(robots=r, containers=c)
base = ScenarioSystem(scn, horizon_for_depth(scn, 30))
enc = base.enc
extra = {}


def label(st):
    return (st.name, st.agent, tuple((k, v) for k, v in st.choice if k != "duration"))


def optimistic_pairs(levels=30):
    s0 = base.initial()
    seen, level = {s0}, {s0}
    for _ in range(levels):
        level = {s2 for s in level for _, s2 in base.successors(s)} - seen
        seen |= level
    fp = {}
    for s in seen:
        for st, _ in base.successors(s):
            info, key = step_info(scn, s, st), label(st)
            old = fp.get(key, (st.agent, (frozenset(), frozenset())))
            both = None if old[1] is None or info[1] is None else (old[1][0] | info[1][0],
                                                                    old[1][1] | info[1][1])
            fp[key] = (st.agent, both)
    pairs = {}
    for x, (ax, fx) in fp.items():
        for y, (ay, fy) in fp.items():
            if (ax is not None and ay is not None and ax > ay and fx is not None
                    and fy is not None and not conflict(fx, fy)):
                pairs.setdefault(x, []).append(y)
    return pairs


def match(i, key):
    name, a, choice = key
    sel = enc.sel(i)
    conj = [enc.picked(sel, BY_NAME[name], a)]
    for k, v in choice:
        value = scn.resources.index(str(v)) if k == "resource" else int(v)
        conj.append(getattr(sel, ARG_FIELD[k]) == value)
    return z3.And(conj)


class Strengthened:
    def __init__(self, base):
        self.base, self.open_at, self.template = base, {}, None

    def __getattr__(self, name):
        return getattr(self.base, name)

    def init(self):
        inv = extra.get("inv")
        return z3.And(self.base.init(), inv) if inv is not None else self.base.init()

    def trans(self, i):
        t = [self.base.trans(i)]
        if variant == "lemmas":
            t.append(shift(self.base, extra["inv"], 0, i + 1))
        elif variant == "below":
            for p in self.open_at.get(i, ()):
                for kind, at in (("state", i), ("step", i - 1)):
                    b = self.base.bad(p, kind, at) if at >= 0 else None
                    if b is not None:
                        t.append(z3.Not(b))
        elif variant == "por" and i > 0:
            if self.template is None:
                v = enc.sv(0)
                cons = [z3.Implies(match(0, x), z3.Not(z3.Or([
                    z3.And(match(1, y), enc.guard_for(v, BY_NAME[y[0]], y[1], enc.sel(1)))
                    for y in ys]))) for x, ys in extra["pairs"].items()]
                self.template = z3.And(cons)
            a, b = enc.sv(0).all_vars(), enc.sv(i - 1).all_vars()
            ren = [(a[n], b[n]) for n in a]
            ren += list(zip(enc.sel(0).fields(), enc.sel(i - 1).fields()))
            ren += list(zip(enc.sel(1).fields(), enc.sel(i).fields()))
            t.append(z3.substitute(self.template, *ren))
        return z3.And(t)


t0 = time.perf_counter()
base.trans(0)      # built before every variant's clock: Houdini would build it anyway
build = time.perf_counter() - t0
t0 = time.perf_counter()
if variant == "por":
    extra["pairs"] = optimistic_pairs()
    note = f"{sum(len(v) for v in extra['pairs'].values())} independent label pairs"
elif variant == "lemmas":
    cands = candidates(enc) + goal_modes(enc)
    kept = houdini(base, cands, 30.0)
    extra["inv"] = z3.And([x for _, x in kept])
    note = f"{len(kept)}/{len(cands)} lemmas"
else:
    note = ""
prep = time.perf_counter() - t0
system = Strengthened(base)
done = []
def progress(p):
    if p.depth >= 0 and not p.building:
        done.append((p.depth, round(p.seconds, 1)))
        system.open_at[p.depth] = list(p.open)
verdicts = bmc_system(system, PROPERTIES, 60, budget, progress)
inside = [d for d in done if d[1] <= budget] or [(-1, 0.0)]
violated = sorted((n, v.depth) for n, v in verdicts.items() if str(v.status) == "violated")
print(json.dumps({"depth": inside[-1][0], "seconds": inside[-1][1], "done": done,
                  "prep": round(prep, 1), "build": round(build, 1), "note": note, "violated": violated}))
"""

VARIANTS = ("plain", "por", "lemmas", "below")


def paths(r: int, c: int, longest: int) -> None:
    """Paths of each length from the initial state, all of them and those the peephole rule
    keeps (a step of a lower-numbered agent right after a step it commutes with, both
    enabled before the first, is excluded), and the states each reaches."""
    from collections import defaultdict

    from promisecheck.proofs.system import ScenarioSystem
    from promisecheck.scenarios.xenonite import xenonite
    system = ScenarioSystem(xenonite(robots=r, containers=c))
    succ: dict = {}

    def successors(s):
        if s not in succ:
            succ[s] = system.successors(s)
        return succ[s]
    s0 = system.initial()
    full: dict = {s0: 1}
    kept: dict = {(s0, None, None): 1}      # (state, last step, the state before it)
    for k in range(1, longest + 1):
        nf: dict = defaultdict(int)
        for s, n in full.items():
            for _, s2 in successors(s):
                nf[s2] += n
        nk: dict = defaultdict(int)
        for (s, last, before), n in kept.items():
            for st, s2 in successors(s):
                if (last is not None and last.agent is not None and st.agent is not None
                        and last.agent > st.agent
                        and st in {x for x, _ in successors(before)}
                        and system.independent(before, last, st)):
                    continue
                nk[(s2, st, s)] += n
        full, kept = nf, nk
        states = len({s for s, _, _ in kept})
        print(f"{r}x{c} length {k:3d}: paths {sum(full.values()):>10,} all, "
              f"{sum(kept.values()):>10,} kept; states {len(full):>6,} all, {states:>6,} kept",
              flush=True)


def run(r: int, c: int, budget: float, variant: str) -> dict:
    out = subprocess.run([sys.executable, "-c", CHILD, str(r), str(c), str(budget), variant],
                         capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", default="2x2")
    ap.add_argument("--budget", type=float, default=60.0)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--variants", default=",".join(VARIANTS))
    ap.add_argument("--paths", type=int, default=0, help="count paths up to this length instead")
    args = ap.parse_args()
    if args.paths:
        for size in args.sizes.split(","):
            paths(*(int(x) for x in size.split("x")), args.paths)
        return
    variants = args.variants.split(",")
    for size in args.sizes.split(","):
        r, c = (int(x) for x in size.split("x"))
        got: dict[str, list[dict]] = {v: [] for v in variants}
        for rep in range(args.repeats):
            for v in variants:
                res = run(r, c, args.budget, v)
                got[v].append(res)
                note = f", {res['note']}" if res["note"] else ""
                print(f"  {size} {v:<7} run {rep + 1}: depth {res['depth']} at {res['seconds']} s"
                      f" (build {res['build']} s, prep {res['prep']} s{note};"
                      f" violated {res['violated']}); done {res['done']}", flush=True)
        plain = got[variants[0]]
        for v in variants:
            runs = sorted(got[v], key=lambda x: (x["depth"], -x["seconds"]))
            middle = runs[len(runs) // 2]           # the median run: deepest, then fastest
            depth, secs = middle["depth"], middle["seconds"]
            agree = all(x["violated"] == plain[0]["violated"] for x in got[v])
            print(f"{size} {v:<7} depth in {args.budget:g} s: {depth} (the median run, at {secs:g} s); "
                  f"violated properties {'agree' if agree else 'DIFFER'} with {variants[0]}",
                  flush=True)


if __name__ == "__main__":
    main()
