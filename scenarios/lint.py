"""`promisecheck lint`: warnings about a scenario file that loads and compiles.

Each warning is one line `FILE:LINE:COL: warning: ...`.  Those marked "(heuristic)" rest on
delete-relaxed reachability — actions applied whenever the positive atoms of their condition
have been reached, nothing ever deleted — which over-approximates what can happen, so such a
warning can be wrong only by missing something: negated conditions, timing and the executive's
choices are ignored, and a fact that is only ever promised counts as reachable.
"""
from __future__ import annotations

import itertools
from typing import Mapping

from promisecheck.model.formula import GAnd, GAtom, GNode, parse_formula
from promisecheck.model.scenario import (
    Atom,
    Scenario,
    ScenarioSpec,
    compile_scenario,
    instantiate_action,
)
from promisecheck.scenarios.loader import Loaded, load
from promisecheck.scenarios.sexpr import Sx


def lint(path: str, parameters: Mapping[str, object] | None = None) -> list[str]:
    """Load, compile, and return the warnings (an InputError if the file is wrong)."""
    loaded = load(path, parameters)
    scn = compile_scenario(loaded.spec)
    return (unused_predicates(loaded) + unproducible_promises(loaded)
            + unformulable_goal_classes(loaded, scn))


def _at(loaded: Loaded, key: str) -> str:
    n: Sx | None = loaded.positions.get(key)
    return f"{n.source}:{n.line}:{n.column}" if n is not None else loaded.spec.source


def _mentioned(spec: ScenarioSpec) -> set[str]:
    """Predicates some formula, effect, fact or promise of the scenario names."""
    texts = [c.formula for a in spec.actions for c in a.conditions]
    for g in spec.goal_classes:
        texts += [t for t in (g.precondition, g.objective, g.bindings) if t]
        texts += [p.when for p in g.plans if p.when]
    texts.append(spec.end_condition)
    names: set[str] = set()
    for t in texts:
        names |= {p for p in _preds(parse_formula(t))}
    names |= {e.pred for a in spec.actions for e in a.effects}
    names |= {e.pred for a in spec.actions for _, e in a.timer_effects}
    names |= {p.pred for g in spec.goal_classes for p in g.promises}
    names |= {f[0] for f in (*spec.shared_facts, *spec.static_facts)}
    names |= {f[0] for ag in spec.agents for f in ag.local_facts}
    return names


def _preds(f) -> set[str]:
    from promisecheck.model.formula import And, Exists, Forall, Imply, Not, Or, Pred
    if isinstance(f, Pred):
        return {f.name}
    if isinstance(f, (And, Or)):
        return set().union(*(_preds(c) for c in f.children))
    if isinstance(f, Not):
        return _preds(f.child)
    if isinstance(f, Imply):
        return _preds(f.a) | _preds(f.b)
    if isinstance(f, (Forall, Exists)):
        return _preds(f.body)
    return set()


def unused_predicates(loaded: Loaded) -> list[str]:
    """Predicates the domain declares that nothing in the scenario or domain mentions."""
    used = _mentioned(loaded.spec)
    return [f"{_at(loaded, 'predicate ' + p.name)}: warning: unused predicate '{p.name}': no "
            "condition, effect, fact, promise or goal mentions it"
            for p in loaded.spec.predicates if p.name not in used]


def _unifies(terms: tuple[str, ...], effect_terms: tuple[str, ...]) -> bool:
    return len(terms) == len(effect_terms) and all(
        a.startswith("?") or b.startswith("?") or a == b for a, b in zip(terms, effect_terms))


def unproducible_promises(loaded: Loaded) -> list[str]:
    """Promises whose literal (with its sign) no action or timer effect can make true."""
    spec, out = loaded.spec, []
    effects = [e for a in spec.actions for e in a.effects]
    effects += [e for a in spec.actions for _, e in a.timer_effects]
    for g in spec.goal_classes:
        for i, p in enumerate(g.promises):
            if not any(e.pred == p.pred and e.positive == (not p.negated)
                       and _unifies(p.terms, e.terms) for e in effects):
                lit = f"({p.pred}{''.join(' ' + t for t in p.terms)})"
                lit = f"(not {lit})" if p.negated else lit
                out.append(f"{_at(loaded, f'promise {g.name} {i}')}: warning (heuristic): "
                           f"goal class {g.name} promises {lit}, which no action effect can "
                           "produce")
    return out


def _positive(g: GNode | None) -> set[Atom]:
    if g is None:
        return set()
    kids = g.children if isinstance(g, GAnd) else (g,)
    return {c.atom for c in kids if isinstance(c, GAtom)}


def relaxed_reachable(scn: Scenario) -> set[Atom]:
    """Atoms reachable when nothing is ever deleted (see the module docstring)."""
    spec = scn.spec
    facts = set(scn.init_shared) | set(scn.static)
    for local, st in zip(scn.init_local, scn.agent_static):
        facts |= set(local) | set(st)
    objects = {t: list(v) for t, v in spec.objects.items()}
    objects.setdefault("object", sorted({o for v in spec.objects.values() for o in v}))
    ground = [instantiate_action(scn, a.name, args) for a in spec.actions
              for args in itertools.product(*(objects.get(t, ()) for _, t in a.params))]
    promised = [(_positive(s.precondition), {p.atom for p in s.promises if not p.negated})
                for s in scn.slots]
    changed = True
    while changed:
        changed = False
        for act in ground:
            new = (set(act.adds) | {a for _, a, pos in act.timer_effects if pos}) - facts
            if new and _positive(act.condition) <= facts:
                facts |= new
                changed = True
        for need, gives in promised:
            if gives - facts and need <= facts:
                facts |= gives
                changed = True
    return facts


def unformulable_goal_classes(loaded: Loaded, scn: Scenario) -> list[str]:
    """Goal classes with no slot, or whose every slot needs a fact no run can reach."""
    reach = relaxed_reachable(scn)
    out = []
    for g in loaded.spec.goal_classes:
        slots = [s for s in scn.slots if s.cls == g.name]
        where = _at(loaded, f"goal-class {g.name}")
        if not slots:
            out.append(f"{where}: warning: goal class {g.name} has no grounding: for every "
                       "agent and binding a static fact of its precondition is false")
            continue
        missing = [sorted(_positive(s.precondition) - reach) for s in slots]
        if all(missing):
            p, terms = missing[0][0]
            out.append(f"{where}: warning (heuristic): no reachable fact can formulate goal "
                       f"class {g.name}: e.g. ({p}{''.join(' ' + t for t in terms)}) is never "
                       "reached")
    return out
