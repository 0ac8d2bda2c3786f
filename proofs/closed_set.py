"""The explicit search's proof as a file: a closed set of state classes, re-checked by two solvers.

When the explicit search (proofs/explicit.py) exhausts its states and no property is violated,
its certificate is the set it visited, read on the encoding: members P₁ … Pₙ, each a predicate
over one state's variables (the state itself, or for the search with times relative to now its
class, proofs/timeshift.py `state_is`), and for each member the members its successors lie in.
With I = P₁ ∨ … ∨ Pₙ the conditions are those of any inductive invariant
(proofs/certificate.py) —

    Init ⇒ I,   Pᵤ ∧ T ⇒ ∨_{v ∈ next(u)} Pᵥ′ for every u,   Pᵤ ⇒ ¬bad_state,   Pᵤ ∧ T ⇒ ¬bad_step

— asked one member at a time: the successor lists only choose the questions (a wrong list
makes a condition fail, never pass).  `check_closed_set` asks every question of a fresh z3
QF_BV solver, then of Yices 2 (one incremental run per condition); the set counts only when
both say unsat throughout.

The file (`check --certificates DIR` writes DIR/PROPERTY.cert.json, `promisecheck certify FILE`
re-checks it) holds the members as SMT-LIB2 over state 0's variable names, the successor
lists, which system they are over (the plain encoding with its `max_now`, or `HorizonSystem`
with its horizon) and the scenario's arguments; nothing of the executive or the search is
needed to check it.
"""
from __future__ import annotations

import json
import time
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import z3

from promisecheck.model.errors import InputError
from promisecheck.proofs.certificate import (
    Condition,
    read_assertions,
    shift,
    yices_check_condition,
)
from promisecheck.proofs.verdict import INTERRUPT_REASONS

KIND = "closed-set"


@dataclass
class ClosedSetCertificate:
    """`members_smt2`: one assert per member, in order; `nexts[u]`: the indices of the members
    u's successors lie in; `init`: the member the initial state is in (None: the initial
    predicate is asked against the whole set); `system`: {"system": "plain", "max_now": m} or
    {"system": "horizon", "horizon": h}, plus "monitors"."""
    properties: tuple[str, ...]
    engine: str
    members_z: bytes
    """The members' SMT-LIB2 text, zlib-compressed (a verdict crosses processes with it)."""
    nexts: list[list[int]]
    init: int | None
    system: dict
    checks: dict[str, str] = field(default_factory=dict)

    @classmethod
    def of(cls, properties: tuple[str, ...], engine: str, text: str, nexts: list[list[int]],
           init: int | None, system: dict, checks: dict[str, str] | None = None
           ) -> "ClosedSetCertificate":
        return cls(properties, engine, zlib.compress(text.encode(), 1), nexts, init, system,
                   dict(checks or {}))

    @property
    def members_smt2(self) -> str:
        return zlib.decompress(self.members_z).decode()

    @property
    def confirmed(self) -> bool:
        return bool(self.checks) and all(v == "unsat" for v in self.checks.values())

    def readable(self) -> list[str]:
        """What the certificate is, in a few lines (the file's `readable`)."""
        links = sum(len(x) for x in self.nexts)
        where = (f"the plain encoding (exact to time {self.system.get('max_now')})"
                 if self.system.get("system") == "plain"
                 else f"HorizonSystem (every state up to time {self.system.get('horizon')})")
        classes = "state classes (times relative to now)" if self.engine == "bfs-relative" \
            else "states"
        first = "the initial state is member " + (str(self.init) if self.init is not None
                                                   else "one of them")
        return [f"a closed set of {self.size} {classes} over {where}, {links} successor links; "
                f"{first}"]

    @property
    def size(self) -> int:
        return len(self.nexts)


def members_smt2(members: list[z3.BoolRef]) -> str:
    s = z3.Solver()
    s.add(*members)
    return s.to_smt2()


def closed_set_system(desc: dict, scn: Any, source: str = "certificate") -> Any:
    """The symbolic system a certificate's members are over, rebuilt from its description."""
    from promisecheck.proofs.system import HorizonSystem, ScenarioSystem
    monitors = desc.get("monitors", True)
    kind = desc.get("system")
    if not isinstance(monitors, bool):
        raise InputError("#system.monitors must be true or false", source=source)
    if kind == "plain":
        m = desc.get("max_now")
        if m is not None and (not isinstance(m, int) or isinstance(m, bool) or m < 0):
            raise InputError("#system.max_now must be a non-negative integer or null", source=source)
        return ScenarioSystem(scn, m, monitors=monitors)
    if kind == "horizon":
        h = desc.get("horizon")
        if not isinstance(h, int) or isinstance(h, bool) or h < 0:
            raise InputError("#system.horizon must be a non-negative integer", source=source)
        system = HorizonSystem(scn, h, monitors=monitors)
        if h > system.enc.w.max_now:
            raise InputError(f"#system.horizon {h} is past the encoding's exact range "
                             f"(0..{system.enc.w.max_now})", source=source)
        return system
    raise InputError(f"#system.system must be 'plain' or 'horizon', not {kind!r}", source=source)


def describe_system(system: Any) -> dict | None:
    """The description `closed_set_system` rebuilds `system` from (None: a system that is not
    built from a scenario, such as the engines' hand-written test systems, has none)."""
    from promisecheck.proofs.system import HorizonSystem, ScenarioSystem
    if not isinstance(system, ScenarioSystem):
        return None
    if isinstance(system, HorizonSystem):
        return {"system": "horizon", "horizon": system.horizon, "monitors": system.monitors}
    return {"system": "plain", "max_now": system.max_now, "monitors": system.monitors}


def check_closed_set(system: Any, cert: ClosedSetCertificate, timeout_s: float | None = 600.0,
                     progress: Callable[[int, int, float, str], None] | None = None,
                     source: str = "certificate") -> ClosedSetCertificate:
    """Ask z3, then Yices 2, every condition of the module docstring for every property of
    `cert`; `cert.checks` records each solver's worst answer.  `timeout_s` bounds each z3
    query and each Yices run."""
    members = read_assertions(system, cert.members_smt2, source)
    if len(members) != cert.size:
        raise InputError(f"{len(members)} members for {cert.size} successor lists", source=source)
    bad = [j for nx in cert.nexts for j in nx if not (isinstance(j, int) and 0 <= j < cert.size)]
    if bad or (cert.init is not None and not 0 <= cert.init < cert.size):
        raise InputError(f"a member index out of range 0..{cert.size - 1}", source=source)
    began = time.monotonic()
    after = [shift(system, p, 0, 1) for p in members]
    init, trans = system.init(), system.trans(0)
    start_is = members[cert.init] if cert.init is not None else z3.Or(members)
    bads_state = z3.Or([_bad(system, n, "state") for n in cert.properties])
    bads_step = z3.Or([_bad(system, n, "step") for n in cert.properties])
    cert.checks["z3"] = _z3_pass(members, after, cert.nexts, init, start_is, trans, bads_state,
                                 bads_step, timeout_s, progress)
    conds = closed_set_conditions(members, after, cert.nexts, init, start_is, trans, bads_state,
                                  bads_step)
    if progress:
        progress(cert.size, cert.size, time.monotonic() - began, "yices")
    worst = "unsat"
    for cond in conds:
        answer = yices_check_condition(cond, timeout_s)
        if answer != "unsat":
            worst = f"{answer} on {cond.label}"
            break
    cert.checks["yices"] = worst
    return cert


def _bad(system: Any, name: str, kind: str) -> z3.BoolRef:
    b = system.bad(name, kind, 0)
    return z3.BoolVal(False) if b is None else b


def closed_set_conditions(members, after, nexts, init, start_is, trans, bad_state, bad_step
                          ) -> list[Condition]:
    """The conditions with one goal per member (what Yices 2 is asked)."""
    return [Condition("init ⇒ I", (init,), (start_is,)),
            Condition("I ∧ T ⇒ I′", (trans,),
                      tuple(z3.Implies(p, z3.Or([after[v] for v in nx] or [z3.BoolVal(False)]))
                            for p, nx in zip(members, nexts))),
            Condition("I ⇒ P (state claims)", (), tuple(z3.Implies(p, z3.Not(bad_state))
                                                       for p in members)),
            Condition("I ∧ T ⇒ P (step claims)", (trans,),
                      tuple(z3.Implies(p, z3.Not(bad_step)) for p in members))]


def _z3_pass(members, after, nexts, init, start_is, trans, bad_state, bad_step,
             timeout_s, progress) -> str:
    """"unsat" when z3 refutes every per-member question, else its first other answer."""
    first = _ask(timeout_s, init, z3.Not(start_is))
    if first != "unsat":
        return f"{first} on init ⇒ I"
    start = last = time.monotonic()
    for u, p in enumerate(members):
        if progress and time.monotonic() - last > 5.0:
            last = time.monotonic()
            progress(u, len(members), last - start, "z3")
        closure = z3.Not(z3.Or([after[v] for v in nexts[u]])) if nexts[u] else z3.BoolVal(True)
        for label, query in (("I ∧ T ⇒ I′", (p, trans, closure)),
                             ("I ⇒ P (state claims)", (p, bad_state)),
                             ("I ∧ T ⇒ P (step claims)", (p, trans, bad_step))):
            answer = _ask(timeout_s, *query)
            if answer != "unsat":
                return f"{answer} on {label} (member {u})"
    return "unsat"


def _ask(timeout_s: float | None, *assertions: z3.BoolRef) -> str:
    s = z3.SolverFor("QF_BV")
    if timeout_s is not None:
        s.set("timeout", max(1, int(timeout_s * 1000)))
    s.add(*assertions)
    r = s.check()
    if r == z3.unknown:
        if s.reason_unknown() in INTERRUPT_REASONS:
            raise KeyboardInterrupt
        return f"unknown ({s.reason_unknown()})"
    return str(r)


# ---------------------------------------------------------------------------- files
def write_closed_set(path: str | Path, cert: ClosedSetCertificate, name: str,
                     scenario_args: dict[str, Any]) -> Path:
    """The certificate of property `name` as JSON (never overwriting a file)."""
    out = Path(path)
    if out.exists():
        raise InputError("exists; refusing to overwrite it", source=str(out))
    doc = {"format": "promisecheck-certificate", "kind": KIND, "property": name,
           "engine": cert.engine, "scenario_args": scenario_args, "checks": cert.checks,
           "system": cert.system, "init": cert.init, "successors": cert.nexts,
           "members_smt2": cert.members_smt2, "readable": cert.readable()}
    out.write_text(json.dumps(doc, indent=1))
    return out


def read_closed_set(doc: dict, name: str, source: str) -> ClosedSetCertificate:
    """The certificate in a parsed file (its format already checked)."""
    nexts, text, init = doc.get("successors"), doc.get("members_smt2"), doc.get("init")
    if not (isinstance(nexts, list) and nexts and all(isinstance(x, list) for x in nexts)):
        raise InputError("#successors must be a non-empty list of lists of member indices",
                         source=source)
    if not isinstance(text, str):
        raise InputError("#members_smt2 must be SMT-LIB2 text", source=source)
    if init is not None and (not isinstance(init, int) or isinstance(init, bool)):
        raise InputError("#init must be a member index or null", source=source)
    system = doc.get("system")
    if not isinstance(system, dict):
        raise InputError("#system must be an object", source=source)
    return ClosedSetCertificate.of((name,), str(doc.get("engine")), text, nexts, init, system)


__all__ = ["ClosedSetCertificate", "check_closed_set", "closed_set_conditions", "closed_set_system",
           "describe_system", "members_smt2", "write_closed_set", "read_closed_set", "KIND"]
