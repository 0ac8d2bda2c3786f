"""Goal expansion through unified-planning: plan, validate, hand the executive a sequence.

`pddl` writes a goal's domain and problem (promises as timed initial literals), `worker` runs
each planner call in a subprocess killed at its limit, `validate` checks every plan with
unified-planning's validator and VAL, `solve` is one planner call on a goal, and `expander`
is the executive's `Expander`.  docs/planning.md has the details and measured times.
"""
