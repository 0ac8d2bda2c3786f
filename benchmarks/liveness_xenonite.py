"""The liveness search on Xenonite: every property, a size, with or without promises.

    python benchmarks/liveness_xenonite.py ROBOTS CONTAINERS PROMISES(0|1) BUDGET_S MAX_STATES
"""
import time, sys
from promisecheck.scenarios.xenonite import xenonite
from promisecheck.proofs.lasso import check_liveness
t=time.time()
scn = xenonite(robots=int(sys.argv[1]), containers=int(sys.argv[2]), promises=sys.argv[3]=="1")
out = check_liveness(scn, ("goals_finish","waits_end","no_livelock"), budget=float(sys.argv[4]), max_states=int(sys.argv[5]))
for p,v in out.items(): print(p, v.describe()[:220], None if v.trace is None else (len(v.trace.steps), v.trace.loop))
print(round(time.time()-t,1))
