"""The executive and the encoding as the same system: z3's successors of an executive state."""
from __future__ import annotations

import z3

from promisecheck.encodings.layout import decode_state, encode_state, model_values, state_equals
from promisecheck.encodings.transition import Encoding
from promisecheck.model.state import State, Step


def z3_successors(enc: Encoding, s: State, limit: int = 10_000) -> set[tuple[Step, State]]:
    """Every (labelled step, next state) that the transition relation allows from `s`,
    enumerated by blocking each found (selector, next state) pair in turn."""
    solver = z3.Solver()
    v, w = enc.sv(0), enc.sv(1)
    solver.add(state_equals(v, encode_state(enc.lay, s)))
    solver.add(enc.transition(0))
    out: set[tuple[Step, State]] = set()
    while len(out) < limit and solver.check() == z3.sat:
        m = solver.model()
        step = enc.decode_step(m, 0)
        vals = model_values(w, m)
        nxt = decode_state(enc.lay, vals)
        out.add((step, nxt))
        solver.add(z3.Not(z3.And(enc.step_equals(0, step), state_equals(w, vals))))
    return out
