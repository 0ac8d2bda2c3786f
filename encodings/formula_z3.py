"""The From/Until of ``model/formula.py`` as quantifier-free z3 terms over bit-vector times.

Times are unsigned bit-vectors of the caller's width. An optional time is an
:class:`OptTime`; when ``has`` is false its ``t`` means nothing. A goal map sends a promise's
key to the condition under which that promise is in the goal list; keys that are absent are
never in it, and no key is in a list whose time is absent. Ties between equal times go to the
earlier promise or child, exactly as in ``promised_times``.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Hashable, Iterable, Mapping, Sequence

import z3

from promisecheck.model.formula import (
    SEMANTICS,
    Atom,
    GAnd,
    GAtom,
    GEq,
    GExists,
    GForall,
    GNode,
    GNot,
    GOr,
    Semantics,
    cx_root,
)

Goals = Mapping[Hashable, z3.BoolRef]


@dataclass(frozen=True, eq=False)
class OptTime:
    """A time that may be absent (the code's −1, the paper's ∞)."""
    has: z3.BoolRef
    t: z3.BitVecRef


@dataclass(frozen=True, eq=False)
class ZPromise:
    """A promise on one atom; present = it exists and is active in this state."""
    key: Hashable
    present: z3.BoolRef
    negated: bool
    valid_at: z3.BitVecRef


@dataclass(frozen=True, eq=False)
class ZPromised:
    """sat, From, Until and their goal maps of one node, as z3 terms."""
    sat: z3.BoolRef
    from_: OptTime
    until: OptTime
    from_goals: Goals
    until_goals: Goals


def z3_all(conds: Iterable[z3.BoolRef]) -> z3.BoolRef:
    conds = list(conds)
    return z3.BoolVal(True) if not conds else conds[0] if len(conds) == 1 else z3.And(conds)


def z3_any(conds: Iterable[z3.BoolRef]) -> z3.BoolRef:
    conds = list(conds)
    return z3.BoolVal(False) if not conds else conds[0] if len(conds) == 1 else z3.Or(conds)


def _absent(width: int) -> OptTime:
    return OptTime(z3.BoolVal(False), z3.BitVecVal(0, width))


def _first_min(times: Sequence[OptTime], width: int) -> tuple[OptTime, list[z3.BoolRef]]:
    """The minimum of the present times, and wins[i] = i is the first present minimal one:
    wins[i] = has_i ∧ ∀j<i ¬(has_j ∧ t_j ≤ t_i) ∧ ∀j>i ¬(has_j ∧ t_j < t_i)."""
    wins = [z3_all([a.has]
                 + [z3.Not(z3.And(b.has, z3.ULE(b.t, a.t))) for b in times[:i]]
                 + [z3.Not(z3.And(b.has, z3.ULT(b.t, a.t))) for b in times[i + 1:]])
            for i, a in enumerate(times)]
    t: z3.BitVecRef = z3.BitVecVal(0, width)
    for win, time in reversed(list(zip(wins, times))):
        t = z3.If(win, time.t, t)
    return OptTime(z3_any(x.has for x in times), t), wins


def _max(times: Sequence[OptTime], width: int) -> OptTime:
    """The maximum of the present times."""
    best = _absent(width)
    for time in times:
        take = z3.And(time.has, z3.Or(z3.Not(best.has), z3.ULT(best.t, time.t)))
        best = OptTime(z3.Or(best.has, time.has), z3.If(take, time.t, best.t))
    return best


def _collect(guard: z3.BoolRef,
             parts: Iterable[tuple[z3.BoolRef, Goals]]) -> dict[Hashable, z3.BoolRef]:
    """goals[k] = guard ∧ ∨ {c ∧ part[k] : (c, part) in parts}."""
    found: dict[Hashable, list[z3.BoolRef]] = {}
    for cond, part in parts:
        for key, member in part.items():
            found.setdefault(key, []).append(z3.And(cond, member))
    return {key: z3.And(guard, z3_any(members)) for key, members in found.items()}


def _swap(p: ZPromised) -> ZPromised:
    """The negation: sat flips, From and Until change places with their goal maps."""
    return ZPromised(z3.Not(p.sat), p.until, p.from_, p.until_goals, p.from_goals)


@dataclass(frozen=True, eq=False)
class _Atom:
    value: z3.BoolRef
    promised: OptTime
    promised_goals: Goals
    broken: OptTime
    broken_goals: Goals


class _Builder:
    """Builds each distinct node and atom once, so equal subformulas share their terms."""

    def __init__(self, atom_value: Callable[[Atom], z3.BoolRef],
                 promises_for: Callable[[Atom], Sequence[ZPromise]], now: z3.BitVecRef,
                 semantics: Semantics) -> None:
        self.atom_value = atom_value
        self.promises_for = promises_for
        self.now = now
        self.width = now.size()
        self.semantics = semantics
        self.atoms: dict[Atom, _Atom] = {}
        self.nodes: dict[GNode, ZPromised] = {}

    def atom(self, atom: Atom) -> _Atom:
        if atom not in self.atoms:
            promises = list(self.promises_for(atom))
            promised, promised_goals = self.first(p for p in promises if not p.negated)
            broken, broken_goals = self.first(p for p in promises if p.negated)
            self.atoms[atom] = _Atom(self.atom_value(atom), promised, promised_goals,
                                     broken, broken_goals)
        return self.atoms[atom]

    def first(self, promises: Iterable[ZPromise]) -> tuple[OptTime, Goals]:
        """The first minimal present promise: its time and the goal map {its key}."""
        promises = list(promises)
        time, wins = _first_min([OptTime(p.present, p.valid_at) for p in promises], self.width)
        return time, _collect(z3.BoolVal(True), [(w, {p.key: z3.BoolVal(True)})
                                                  for p, w in zip(promises, wins)])

    def node(self, g: GNode) -> ZPromised:
        if g not in self.nodes:
            kids = [self.node(c) for c in _children(g)]
            build = _CX if self.semantics == "cx" else _PAPER
            self.nodes[g] = build[type(g)](self, g, kids)
        return self.nodes[g]


def _children(g: GNode) -> tuple[GNode, ...]:
    if isinstance(g, GNot):
        return (g.child,)
    return g.children if isinstance(g, (GAnd, GOr, GForall, GExists)) else ()


def _unpromised(b: _Builder, sat: z3.BoolRef) -> ZPromised:
    return ZPromised(sat, _absent(b.width), _absent(b.width), {}, {})


def _cx_atom(b: _Builder, g: GAtom, kids: list[ZPromised]) -> ZPromised:
    """F, U = the first minimal positive, negated promise, whatever the atom's truth (docs/cx.md §5.2)."""
    a = b.atom(g.atom)
    return ZPromised(a.value, a.promised, a.broken, a.promised_goals, a.broken_goals)


def _cx_and(b: _Builder, g: GAnd, kids: list[ZPromised]) -> ZPromised:
    """F: ¬sat ∧ every unsat kid has F: max over them, FG = all their FGs.
    U: sat ∧ kids ≠ ∅ ∧ every kid has U: min, UG = that of the first minimal kid."""
    sat = z3_all(k.sat for k in kids)
    f_has = z3.And(z3.Not(sat), z3_all(z3.Or(k.sat, k.from_.has) for k in kids))
    f_t = _max([OptTime(z3.Not(k.sat), k.from_.t) for k in kids], b.width).t
    fg = _collect(f_has, [(z3.Not(k.sat), k.from_goals) for k in kids])
    low, wins = _first_min([k.until for k in kids], b.width)
    u_has = z3_all([sat, z3.BoolVal(bool(kids))] + [k.until.has for k in kids])
    ug = _collect(u_has, zip(wins, (k.until_goals for k in kids)))
    return ZPromised(sat, OptTime(f_has, f_t), OptTime(u_has, low.t), fg, ug)


def _cx_or(b: _Builder, g: GOr, kids: list[ZPromised]) -> ZPromised:
    """F: ¬sat: min over the kids with F, FG = that of the first minimal kid.
    U: sat ∧ every sat kid has U: max over them, UG = UGs of the unsat kids with U (bug)."""
    sat = z3_any(k.sat for k in kids)
    low, wins = _first_min([k.from_ for k in kids], b.width)
    f_has = z3.And(z3.Not(sat), low.has)
    fg = _collect(f_has, zip(wins, (k.from_goals for k in kids)))
    u_has = z3.And(sat, z3_all(z3.Or(z3.Not(k.sat), k.until.has) for k in kids))
    u_t = _max([OptTime(k.sat, k.until.t) for k in kids], b.width).t
    ug = _collect(u_has, [(z3.And(z3.Not(k.sat), k.until.has), k.until_goals) for k in kids])
    return ZPromised(sat, OptTime(f_has, low.t), OptTime(u_has, u_t), fg, ug)


def _cx_quantifier(b: _Builder, g: GForall | GExists, kids: list[ZPromised]) -> ZPromised:
    """Never promised (docs/cx.md §5.3)."""
    return _unpromised(b, (z3_all if isinstance(g, GForall) else z3_any)(k.sat for k in kids))


def _cx_eq(b: _Builder, g: GEq, kids: list[ZPromised]) -> ZPromised:
    return _unpromised(b, z3.BoolVal(g.a == g.b))


def _not(b: _Builder, g: GNot, kids: list[ZPromised]) -> ZPromised:
    return _swap(kids[0])


def _paper_atom(b: _Builder, g: GAtom, kids: list[ZPromised]) -> ZPromised:
    """From = now if true else the first minimal promise; Until = now if false else the first
    minimal promise of the complement."""
    a = b.atom(g.atom)
    return _paper_literal(b, a.value, a.promised, a.promised_goals, a.broken, a.broken_goals)


def _paper_literal(b: _Builder, sat: z3.BoolRef, promised: OptTime, promised_goals: Goals,
                   broken: OptTime, broken_goals: Goals) -> ZPromised:
    from_ = OptTime(z3.Or(sat, promised.has), z3.If(sat, b.now, promised.t))
    until = OptTime(z3.Or(z3.Not(sat), broken.has), z3.If(sat, broken.t, b.now))
    return ZPromised(sat, from_, until, _collect(z3.Not(sat), [(z3.BoolVal(True), promised_goals)]),
                     _collect(sat, [(z3.BoolVal(True), broken_goals)]))


def _paper_eq(b: _Builder, g: GEq, kids: list[ZPromised]) -> ZPromised:
    """A constant literal: From = now if true, Until = now if false."""
    absent = _absent(b.width)
    return _paper_literal(b, z3.BoolVal(g.a == g.b), absent, {}, absent, {})


def _paper_and(b: _Builder, g: GNode, kids: list[ZPromised]) -> ZPromised:
    """From = max From if every kid has one (now if no kids), goals of every kid;
    Until = now without goals if unsat, else min over the present Untils, goals of the first
    minimal kid (as ``_paper_and`` of model/formula.py)."""
    sat = z3_all(k.sat for k in kids)
    if not kids:
        return ZPromised(sat, OptTime(z3.BoolVal(True), b.now), _absent(b.width), {}, {})
    f_has = z3_all(k.from_.has for k in kids)
    fg = _collect(f_has, [(z3.BoolVal(True), k.from_goals) for k in kids])
    low, wins = _first_min([k.until for k in kids], b.width)
    until = OptTime(z3.Or(z3.Not(sat), low.has), z3.If(sat, low.t, b.now))
    ug = _collect(z3.And(sat, low.has), zip(wins, (k.until_goals for k in kids)))
    return ZPromised(sat, OptTime(f_has, _max([k.from_ for k in kids], b.width).t), until, fg, ug)


def _paper_or(b: _Builder, g: GNode, kids: list[ZPromised]) -> ZPromised:
    """The De Morgan dual of the conjunction: (or a b) = (not (and (not a) (not b)))."""
    return _swap(_paper_and(b, g, [_swap(k) for k in kids]))


_CX = {GAtom: _cx_atom, GEq: _cx_eq, GNot: _not, GAnd: _cx_and, GOr: _cx_or,
       GForall: _cx_quantifier, GExists: _cx_quantifier}
_PAPER = {GAtom: _paper_atom, GEq: _paper_eq, GNot: _not, GAnd: _paper_and, GOr: _paper_or,
          GForall: _paper_and, GExists: _paper_or}


def z3_promised_times(g: GNode, atom_value: Callable[[Atom], z3.BoolRef],
                      promises_for: Callable[[Atom], Sequence[ZPromise]], now: z3.BitVecRef,
                      semantics: Semantics = "cx", shared: dict | None = None) -> ZPromised:
    """promised_times of model/formula.py as z3 terms; promises_for lists an atom's promises
    of both signs in tie-breaking order, and their valid_at have the width of now.  Calls that
    pass the same `shared` dict (and the same views, promises and now) share equal atoms and
    subformulas: the encoding asks this for every goal slot of an agent."""
    if semantics not in SEMANTICS:
        raise ValueError(f"unknown semantics {semantics!r}; expected 'cx' or 'paper'")
    root = cx_root(g) if semantics == "cx" else g
    if shared is None:
        return _Builder(atom_value, promises_for, now, semantics).node(root)
    if semantics not in shared:
        shared[semantics] = _Builder(atom_value, promises_for, now, semantics)
    return shared[semantics].node(root)


def z3_formulable(zp: ZPromised, now: z3.BitVecRef, lookahead: int,
                  semantics: Semantics = "cx", promises_enabled: bool = True) -> z3.BoolRef:
    """The lookahead test (docs/cx.md §6). cx: sat ∨ (F.has ∧ now ≤ F ∧ F − now < lt);
    paper: sat ∨ (From.has ∧ From ≤ now + lt). Computed one bit wider than needed, so
    now + lt cannot wrap."""
    if semantics not in SEMANTICS:
        raise ValueError(f"unknown semantics {semantics!r}; expected 'cx' or 'paper'")
    if lookahead < 0:
        raise ValueError(f"lookahead must be >= 0, got {lookahead}")
    if not promises_enabled:
        return zp.sat
    width = max(now.size(), lookahead.bit_length()) + 1
    start, t = z3.ZeroExt(width - now.size(), now), z3.ZeroExt(width - now.size(), zp.from_.t)
    window = z3.BitVecVal(lookahead, width)
    if semantics == "cx":
        promised = z3.And(zp.from_.has, z3.ULE(start, t), z3.ULT(t - start, window))
    else:
        promised = z3.And(zp.from_.has, z3.ULE(t, start + window))
    return z3.Or(zp.sat, promised)
