"""Scenario files: read, expand, check every name against the PDDL domain, build a ScenarioSpec.

The format is docs/scenario-format.md.  Every error is an InputError at FILE:LINE:COL of the
token that is wrong (the scenario file, the file it extends, or the PDDL domain/problem), and
is raised before anything is compiled; reading never writes anything.
"""
from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass, field
from typing import Mapping

from promisecheck.model.errors import InputError
from promisecheck.model.formula import parse_formula
from promisecheck.model.scenario import (
    ActionSpec,
    AgentSpec,
    ConditionSpec,
    EffectSpec,
    GoalClassSpec,
    Options,
    PlanSpec,
    PredicateSpec,
    PromiseSpec,
    ScenarioSpec,
)
from promisecheck.scenarios.macros import INT, Env, Value, expand, expand_one, whole
from promisecheck.scenarios.pddl_domain import read_domain, read_problem, typed_list
from promisecheck.scenarios.sexpr import Sx, read_file, to_text
from promisecheck.scenarios.up_check import cross_check

CLAUSES = ("domain", "problem", "parameter", "let", "objects", "local-predicates", "resources",
           "planner-prune",
           "facts", "agent", "action", "structure", "goal-class", "end", "options", "horizon",
           "catalogue", "extends", "set")
ONCE = ("domain", "problem", "objects", "local-predicates", "resources", "facts", "structure",
        "planner-prune",
        "end", "options", "horizon", "catalogue", "extends")
BUGS = ("promises-at-formulation", "keep-locks-on-failure", "keep-promises-on-failure",
        "reject-to-formulated", "take-delayed-resource")
CONNECTIVES = ("and", "or", "not", "imply", "forall", "exists", "=")


@dataclass(frozen=True)
class CatalogueInfo:
    """What a catalogue entry adds to its scenario: the expected verdicts and depth.
    `expected` has every safety property (default holds); `liveness` only the liveness
    properties the entry states a verdict for (over its whole abstract graph)."""
    description: str
    depth: int
    expected: Mapping[str, str]
    planted: str | None
    slow: bool
    liveness: Mapping[str, str] = field(default_factory=dict)


@dataclass(frozen=True)
class Loaded:
    """A loaded scenario file: the spec, the files read, and their contents' hash."""
    spec: ScenarioSpec
    path: str
    sha256: str
    parameters: Mapping[str, Value]
    catalogue: CatalogueInfo | None = None
    positions: Mapping[str, Sx] = field(default_factory=dict)
    files: tuple[str, ...] = ()


def file_hash(paths: list[str]) -> str:
    h = hashlib.sha256()
    for p in paths:
        with open(p, "rb") as fh:
            h.update(fh.read())
    return h.hexdigest()


def load(path: str, parameters: Mapping[str, object] | None = None, *,
         promises: bool = True, up_check: bool = True) -> Loaded:
    """Load a scenario file with the given parameter values (others keep their defaults).
    `promises=False` sets every lookahead to 0 (the paper's baseline without promises).
    Once our reader has read everything, the domain and problem are read again by
    unified-planning's reader and the two readings compared (`up_check.cross_check`;
    `up_check=False` skips it, for measuring its cost)."""
    shown = os.path.relpath(path) if not os.path.isabs(path) else path
    forms = read_file(path, shown)
    top = _scenario_form(forms, shown)
    files = [path]
    clauses, env, name, cat = _resolve(top, path, parameters or {}, files)
    b = _Builder(path, env, clauses)
    spec = b.build(name, promises)
    if up_check:
        cross_check(b.dom, b.problem)
    files += b.files
    b.positions.update({f"predicate {k}": v for k, v in b.dom.predicate_nodes.items()})
    return Loaded(spec, path, file_hash(files), dict(env.values), _catalogue(cat, env),
                  b.positions, tuple(files))


def _scenario_form(forms: list[Sx], shown: str) -> Sx:
    if not forms:
        raise InputError("expected (scenario NAME ...), the file is empty", source=shown,
                         line=1, column=1)
    top = forms[0]
    if top.head != "scenario":
        raise top.error("expected (scenario NAME clause...)")
    if len(forms) > 1:
        raise forms[1].error("expected nothing after the (scenario ...) form")
    if len(top.items) < 2 or top.items[1].is_list:
        raise top.error("expected the scenario's name after 'scenario'")
    return top


def _resolve(top: Sx, path: str, given: Mapping[str, object], files: list[str]
             ) -> tuple[list[Sx], Env, Sx, Sx | None]:
    """The clauses after `extends` and parameters are resolved; returns (clauses, env, name
    node, catalogue clause)."""
    own = list(top.items[2:])
    for c in own:
        if not c.is_list or c.head not in CLAUSES + ("for", "by", "if"):
            raise c.error(f"expected a clause ({', '.join(CLAUSES)}), got {_shown_head(c)}")
    ext = [c for c in own if c.head == "extends"]
    sets = {c.items[1].text: c for c in own if c.head == "set" and len(c.items) > 1}
    cat = next((c for c in own if c.head == "catalogue"), None)
    if ext:
        if len(ext) > 1:
            raise ext[1].error("duplicate clause 'extends'")
        other = [c for c in own if c.head not in ("extends", "set", "catalogue")]
        if other:
            raise other[0].error("a scenario that extends another may only (set ...) "
                                 "parameters and give a (catalogue ...)")
        parent_path = _relative(path, ext[0], "extends")
        files.append(parent_path)
        parent = _scenario_form(read_file(parent_path, _shown(parent_path)), _shown(parent_path))
        clauses = [c for c in parent.items[2:] if c.head not in ("catalogue", "extends")]
        for c in clauses:
            if not c.is_list or c.head in ("extends", "set"):
                raise c.error("a scenario that is extended may not itself extend or set")
    else:
        clauses = [c for c in own if c.head not in ("set", "catalogue")]
        for c in own:
            if c.head == "set":
                raise c.error("(set ...) is only allowed with (extends FILE)")
    env = _parameters(clauses, sets, given)
    name = expand_one(top.items[1], env)
    return clauses, env, name, cat


def _shown_head(x: Sx) -> str:
    if not x.is_list:
        return repr(x.text)
    return f"({x.head} ...)" if x.head else "a list without a name"


def _shown(path: str) -> str:
    return os.path.relpath(path) if not os.path.isabs(path) else path


def _relative(base: str, clause: Sx, what: str) -> str:
    if len(clause.items) != 2 or not clause.items[1].quoted:
        raise clause.error(f'expected ({what} "FILE")')
    p = os.path.join(os.path.dirname(clause.source), clause.items[1].text)
    if not os.path.isfile(p):
        raise clause.items[1].error(f"expected an existing file, {p} does not exist")
    return p


def _parameters(clauses: list[Sx], sets: dict[str, Sx], given: Mapping[str, object]) -> Env:
    env = Env()
    decls: dict[str, Sx] = {}
    for c in clauses:
        if c.head == "parameter":
            pname = _name(c, "parameter")
            if pname.text in decls:
                raise pname.error(f"duplicate parameter '{pname.text}'")
            decls[pname.text] = c
            env.values[pname.text] = _param_value(c, sets.get(pname.text), given.get(pname.text))
        elif c.head == "let":
            lname = _name(c, "let")
            if lname.text in env.values:
                raise lname.error(f"duplicate name '{lname.text}'")
            env.values[lname.text] = tuple(x.text for i in c.items[2:] for x in expand(i, env))
    for k, s in sets.items():
        if k not in decls:
            raise s.items[1].error(f"unknown parameter '{k}'; declared: "
                                   f"{', '.join(decls) or 'none'}")
    return env


def _name(c: Sx, what: str) -> Sx:
    if len(c.items) < 2 or c.items[1].is_list:
        raise c.error(f"expected ({what} NAME ...)")
    return c.items[1]


def _param_value(c: Sx, set_clause: Sx | None, given: object) -> Value:
    opts = {o.head: o for o in c.items[2:] if o.is_list}
    for o in c.items[2:]:
        if not o.is_list or o.head not in ("default", "range", "choices"):
            raise o.error("expected (default V...), (range LO HI) or (choices V...)")
    if "default" not in opts:
        raise c.error("expected (default VALUE...) in the parameter")
    nodes = list(opts["default"].items[1:])
    where = opts["default"]
    if set_clause is not None:
        nodes, where = list(set_clause.items[2:]), set_clause
    vals: tuple[str, ...] = tuple(n.text for n in nodes)
    if given is not None:
        vals = tuple(str(x) for x in given) if isinstance(given, (list, tuple)) else (str(given),)
        where = c
    for n in nodes:
        if n.is_list:
            raise n.error("expected a value, got a list")
    if "range" in opts:
        r = opts["range"].items
        if len(r) != 3:
            raise opts["range"].error("expected (range LO HI)")
        lo, hi = whole(r[1], "LO"), whole(r[2], "HI")
        if len(vals) != 1 or not INT.match(vals[0]) or not lo <= int(vals[0]) <= hi:
            raise InputError(f"parameter {c.items[1].text} must be a whole number from {lo} to "
                             f"{hi}, got {' '.join(vals) or 'nothing'}", source=where.source,
                             line=where.line, column=where.column)
    if "choices" in opts:
        ch = [x.text for x in opts["choices"].items[1:]]
        if len(vals) != 1 or vals[0] not in ch:
            raise InputError(f"parameter {c.items[1].text} must be one of {', '.join(ch)}, got "
                             f"{' '.join(vals) or 'nothing'}", source=where.source,
                             line=where.line, column=where.column)
    return vals[0] if len(vals) == 1 and len(opts["default"].items) == 2 else vals


def _catalogue(c: Sx | None, env: Env) -> CatalogueInfo | None:
    if c is None:
        return None
    from promisecheck.properties.claims import PROPERTIES
    from promisecheck.properties.liveness import LIVENESS_PROPERTIES
    known = PROPERTIES + LIVENESS_PROPERTIES
    desc, depth, planted, slow, expected = "", 40, None, False, {p: "holds" for p in PROPERTIES}
    liveness: dict[str, str] = {}
    for o in c.items[1:]:
        h = o.head
        if h == "description" and len(o.items) == 2 and o.items[1].quoted:
            desc = o.items[1].text
        elif h == "depth" and len(o.items) == 2:
            depth = whole(o.items[1], "a depth")
        elif h == "planted" and len(o.items) == 2:
            planted = _property(o.items[1], known)
        elif h == "slow" and len(o.items) == 1:
            slow = True
        elif h == "expect":
            for e in o.items[1:]:
                if not e.is_list or len(e.items) != 2 or \
                        e.items[1].text not in ("holds", "violated"):
                    raise e.error("expected (PROPERTY holds|violated)")
                p = _property(e.items[0], known)
                (liveness if p in LIVENESS_PROPERTIES else expected)[p] = e.items[1].text
        else:
            raise o.error('expected (description "..."), (depth N), (planted PROPERTY), '
                          "(slow) or (expect (PROPERTY holds|violated)...)")
    return CatalogueInfo(desc, depth, expected, planted, slow, liveness)


def _property(n: Sx, known: tuple[str, ...]) -> str:
    if n.text not in known:
        raise n.error(f"unknown property '{n.text}'; expected one of {', '.join(known)}")
    return n.text


class _Builder:
    """Turns the expanded clauses into a ScenarioSpec, checking each name where it is used."""

    def __init__(self, path: str, env: Env, clauses: list[Sx]) -> None:
        self.path, self.env = path, env
        self.positions: dict[str, Sx] = {}
        self.files: list[str] = []
        self.clauses: list[Sx] = []
        seen: dict[str, Sx] = {}
        for c in clauses:
            if c.head in ("parameter", "let"):
                continue
            for x in expand(c, env):
                if not x.is_list or x.head not in CLAUSES or x.head in ("extends", "set"):
                    raise x.error(f"expected a clause ({', '.join(CLAUSES)}), got "
                                  f"{_shown_head(x)}")
                if x.head in ONCE and x.head in seen:
                    raise x.error(f"duplicate clause '{x.head}' (first at line "
                                  f"{seen[x.head].line})")
                seen.setdefault(x.head, x)
                self.clauses.append(x)
        self.first = seen

    # ---------------------------------------------------------------- top level
    def build(self, name: Sx, promises: bool) -> ScenarioSpec:
        top = self.clauses[0] if self.clauses else name
        if "domain" not in self.first:
            raise top.error('expected a (domain "FILE.pddl") clause')
        dom_path = _relative(self.path, self.first["domain"], "domain")
        self.files.append(dom_path)
        self.dom = read_domain(dom_path, _shown(dom_path))
        self.objects = self._objects()
        preds = self._predicates()
        self.resources = self._resources()
        actions = tuple(self._actions())
        classes = tuple(self._goal_classes(promises))
        dynamic = {e.pred for a in actions for e in a.effects}
        dynamic |= {e.pred for a in actions for _, e in a.timer_effects}
        dynamic |= {p.pred for g in classes for p in g.promises}
        facts = self._facts()
        shared = tuple(f for f in facts if f[0] in dynamic)
        static = tuple(f for f in facts if f[0] not in dynamic)
        agents = tuple(self._agents())
        end = self._formula_clause("end", {}, required=True)
        options = self._options()
        horizon = 4000
        if "horizon" in self.first:
            horizon = self._count(self.first["horizon"], "a horizon in seconds")
        suffix = "" if promises else "-nopromises"
        return ScenarioSpec(name.text + suffix, self.objects, preds, actions, classes, agents,
                            shared, static, end, options, horizon, source=_shown(self.path),
                            planner_prune=self._prune())

    def _prune(self) -> tuple[str, ...]:
        c = self.first.get("planner-prune")
        out = []
        for n in (c.items[1:] if c is not None else ()):
            if n.is_list or n.text not in self.dom.actions:
                raise n.error(f"expected an action of the domain in planner-prune, got "
                              f"'{to_text(n)}'")
            out.append(n.text)
        return tuple(out)

    def _all(self, head: str) -> list[Sx]:
        return [c for c in self.clauses if c.head == head]

    def _count(self, clause: Sx, what: str) -> int:
        if len(clause.items) != 2:
            raise clause.error(f"expected ({clause.head} N), N {what}")
        n = whole(clause.items[1], what)
        if n < 0:
            raise clause.items[1].error(f"expected {what} >= 0, got {n}")
        return n

    # ---------------------------------------------------------------- objects and predicates
    def _objects(self) -> dict[str, tuple[str, ...]]:
        out: dict[str, list[str]] = {}
        self.obj_type: dict[str, str] = {}
        known_types = set(self.dom.types) | {"object"}
        if "problem" in self.first:
            p = _relative(self.path, self.first["problem"], "problem")
            self.files.append(p)
            self.problem = read_problem(p, _shown(p))
            pairs = list(self.problem.objects)   # a copy: the scenario's objects are added below
        else:
            self.problem = None
            pairs = []
        clause = self.first.get("objects")
        for group in (clause.items[1:] if clause is not None else ()):
            if not group.is_list or not group.items or group.items[0].is_list:
                raise group.error("expected (TYPE object...)")
            pairs += [(o, group.items[0].text) for o in group.items[1:]]
            out.setdefault(group.items[0].text, [])
            if group.items[0].text not in known_types:
                raise group.items[0].error(f"unknown type '{group.items[0].text}'; the domain "
                                           f"declares: {', '.join(sorted(known_types))}")
        for o, t in pairs:
            if o.is_list:
                raise o.error("expected an object name, got a list")
            name = o.text.upper()    # PDDL names are case-insensitive; objects are upper case
            if name in self.obj_type:
                raise o.error(f"duplicate object '{o.text}'")
            if t not in known_types:
                raise o.error(f"unknown type '{t}' for object {o.text}")
            self.obj_type[name] = t
            out.setdefault(t, []).append(name)
        for c0, t in self.dom.constants.items():
            c = c0.upper()
            if c not in self.obj_type:
                self.obj_type[c] = t
                out.setdefault(t, []).append(c)
            elif self.obj_type[c] != t:
                raise self.dom.constant_nodes[c0].error(
                    f"constant {c} is a {t} here but a {self.obj_type[c]} in the scenario")
        for t in list(out):     # objects of a subtype are objects of its parents too
            parent = self.dom.types.get(t, "object")
            while parent != "object" and parent in known_types:
                out.setdefault(parent, [])
                out[parent] += [o for o in out[t] if o not in out[parent]]
                parent = self.dom.types.get(parent, "object")
        return {t: tuple(v) for t, v in out.items()}

    def _predicates(self) -> tuple[PredicateSpec, ...]:
        local: set[str] = set()
        clause = self.first.get("local-predicates")
        for n in (clause.items[1:] if clause is not None else ()):
            if n.is_list or n.text.lower() not in self.dom.predicates:
                raise n.error(f"unknown predicate '{to_text(n)}' in local-predicates; the "
                              f"domain declares: {', '.join(self.dom.predicates)}")
            local.add(n.text.lower())
        return tuple(PredicateSpec(p, t, p not in local) for p, t in self.dom.predicates.items())

    def _resources(self) -> set[str]:
        clause = self.first.get("resources")
        out: set[str] = set()
        for n in (clause.items[1:] if clause is not None else ()):
            if n.is_list or (n.text not in self.objects and n.text.upper() not in self.obj_type):
                raise n.error(f"expected a type or an object that goals may lock, got "
                              f"'{to_text(n)}'")
            out |= set(self.objects.get(n.text, ())) | ({n.text.upper()} & set(self.obj_type))
        return out

    # ---------------------------------------------------------------- formulas
    def term(self, n: Sx, scope: Mapping[str, str], want: str | None, where: str) -> str:
        """A variable in scope or a declared object, of a type below `want`."""
        if n.is_list:
            raise n.error(f"expected a variable or an object in {where}, got a list")
        name = n.text.lower() if n.text.startswith("?") else n.text.upper()
        if n.text.startswith("?"):
            if name not in scope:
                raise n.error(f"unknown variable {n.text} in {where}; in scope: "
                              f"{', '.join(scope) or 'none'}")
            have = scope[name]
        else:
            if name not in self.obj_type:
                raise n.error(f"unknown object '{n.text}' in {where}")
            have = self.obj_type[name]
        if want is not None and not self.dom.is_subtype(have, want):
            raise n.error(f"type mismatch in {where}: {n.text} is a {have}, expected a {want}")
        return name

    def atom(self, n: Sx, scope: Mapping[str, str], where: str) -> tuple[str, tuple[str, ...]]:
        if not n.is_list or not n.items or n.items[0].is_list:
            raise n.error(f"expected an atom (predicate term...) in {where}, got "
                          f"{'()' if n.is_list else repr(n.text)}")
        p = n.items[0].text.lower()
        if p not in self.dom.predicates:
            raise n.items[0].error(f"unknown predicate '{p}' in {where}; the domain declares: "
                                   f"{', '.join(self.dom.predicates)}")
        types = self.dom.predicates[p]
        if len(n.items) - 1 != len(types):
            raise n.error(f"wrong arity in {where}: {p} takes {len(types)} argument(s) "
                          f"({' '.join(types)}), got {len(n.items) - 1}")
        return p, tuple(self.term(t, scope, w, where) for t, w in zip(n.items[1:], types))

    def literal(self, n: Sx, scope: Mapping[str, str], where: str
                ) -> tuple[bool, tuple[str, tuple[str, ...]]]:
        if n.head == "not" and len(n.items) == 2:
            return False, self.atom(n.items[1], scope, where)
        return True, self.atom(n, scope, where)

    def formula(self, n: Sx, scope: Mapping[str, str], where: str) -> str:
        """Check a PDDL formula against the domain and the scope; its text, single-spaced."""
        self._check_formula(n, dict(scope), where)
        text = to_text(n)
        parse_formula(text, source=f"{n.source}:{n.line}:{n.column}")
        return text

    def _check_formula(self, n: Sx, scope: dict[str, str], where: str) -> None:
        h = n.head
        if h in ("and", "or"):
            for c in n.items[1:]:
                self._check_formula(c, scope, where)
        elif h == "not":
            if len(n.items) != 2:
                raise n.error(f"expected (not F) in {where}")
            self._check_formula(n.items[1], scope, where)
        elif h == "imply":
            if len(n.items) != 3:
                raise n.error(f"expected (imply F G) in {where}")
            for c in n.items[1:]:
                self._check_formula(c, scope, where)
        elif h in ("forall", "exists"):
            if len(n.items) != 3 or not n.items[1].is_list:
                raise n.error(f"expected ({h} (?x - type ...) F) in {where}")
            inner = dict(scope)
            for v, t in typed_list(n.items[1], list(n.items[1].items), True):
                if t not in self.objects and t != "object":
                    raise v.error(f"unknown type '{t}' for {v.text}")
                inner[v.text.lower()] = t
            self._check_formula(n.items[2], inner, where)
        elif h == "=":
            if len(n.items) != 3:
                raise n.error(f"expected (= a b) in {where}")
            for t in n.items[1:]:
                self.term(t, scope, None, where)
        else:
            self.atom(n, scope, where)

    def _formula_clause(self, head: str, scope: Mapping[str, str], required: bool = False,
                        within: Sx | None = None, where: str | None = None) -> str | None:
        pool = [c for c in within.items[2:] if c.head == head] if within else self._all(head)
        if not pool:
            if required:
                at = within or (self.clauses[0] if self.clauses else None)
                msg = f"expected a ({head} FORMULA) clause"
                if at is None:
                    raise InputError(msg, source=_shown(self.path), line=1, column=1)
                raise at.error(msg)
            return None
        c = pool[0]
        if len(pool) > 1:
            raise pool[1].error(f"duplicate clause '{head}'")
        if len(c.items) != 2 or not c.items[1].is_list:
            raise c.error(f"expected ({head} FORMULA), one formula in parentheses")
        return self.formula(c.items[1], scope, where or head)

    # ---------------------------------------------------------------- facts and agents
    def _facts(self) -> list[tuple[str, tuple[str, ...]]]:
        out: list[tuple[str, tuple[str, ...]]] = []
        nodes = list(self.problem.init) if self.problem else []
        clause = self.first.get("facts")
        nodes += list(clause.items[1:]) if clause is not None else []
        for n in nodes:
            pos, a = self.literal(n, {}, "facts")
            if not pos:
                raise n.error("expected a positive fact: the initial state lists what holds")
            out.append(a)
        return out

    def _agents(self) -> list[AgentSpec]:
        out: list[AgentSpec] = []
        seen: dict[str, Sx] = {}
        for c in self._all("agent"):
            n = _name(c, "agent")
            if n.text in seen:
                raise n.error(f"duplicate agent '{n.text}' (first at line {seen[n.text].line})")
            seen[n.text] = n
            robot, local, stall = None, [], False
            for o in c.items[2:]:
                if o.head == "robot" and len(o.items) == 2:
                    robot = self.term(o.items[1], {}, None, f"agent {n.text}")
                elif o.head == "local":
                    for f in o.items[1:]:
                        pos, a = self.literal(f, {}, f"agent {n.text}")
                        local.append(a)
                elif o.head == "may-stall" and len(o.items) == 1:
                    stall = True
                else:
                    raise o.error("expected (robot OBJECT), (local FACT...) or (may-stall)")
            out.append(AgentSpec(n.text, robot, tuple(local), stall))
        if not out:
            raise (self.clauses[0] if self.clauses else None).error(
                "expected at least one (agent NAME ...) clause")
        return out

    # ---------------------------------------------------------------- actions
    def _actions(self) -> list[ActionSpec]:
        extra: dict[str, Sx] = {}
        for c in self._all("action"):
            n = _name(c, "action")
            if n.text not in self.dom.actions:
                raise n.error(f"unknown action '{n.text}'; the domain declares: "
                              f"{', '.join(self.dom.actions)}")
            if n.text in extra:
                raise n.error(f"duplicate action '{n.text}' (first at line {extra[n.text].line})")
            extra[n.text] = c
        return [self._action(a, extra.get(a.name.text)) for a in self.dom.actions.values()]

    def _action(self, a, c: Sx | None) -> ActionSpec:
        where = f"action {a.name.text}"
        scope: dict[str, str] = {}
        for v, t in a.params:
            if t not in self.objects and t != "object" and t not in self.dom.types:
                raise v.error(f"unknown type '{t}' for {v.text} in {where}")
            scope[v.text.lower()] = t
        conds = tuple(ConditionSpec(w, self.formula(f, scope, where)) for w, f in a.conditions)
        effects = []
        for pos, at_start, atom_node in a.effects:
            p, terms = self.atom(atom_node, scope, where)
            effects.append(EffectSpec(p, terms, pos, at_start))
        d = int(a.duration)
        if d != a.duration:
            d = None
        duration = (d, d) if d is not None else None
        pddl, may_fail, timeout, timers = a.duration, False, None, []
        for o in (c.items[2:] if c is not None else ()):
            h = o.head
            if h == "duration" and len(o.items) == 3:
                lo = whole(o.items[1], "a minimum duration")
                hi = whole(o.items[2], "a maximum duration")
                if lo < 0 or hi < lo:
                    raise o.error(f"expected duration bounds 0 <= MIN <= MAX, got {lo} {hi}")
                duration = (lo, hi)
            elif h == "planner-duration" and len(o.items) == 2:
                pddl = self._seconds(o.items[1])
            elif h == "may-fail" and len(o.items) == 1:
                may_fail = True
            elif h == "pending-timeout" and len(o.items) == 2:
                timeout = self._count(o, "a pending timeout in seconds")
            elif h == "timer" and len(o.items) == 3:
                delay = self._count(replace_items(o, o.items[:2]), "a delay in seconds")
                pos, (p, terms) = self.literal(o.items[2], scope, where + " timer")
                timers.append((delay, EffectSpec(p, terms, pos)))
            else:
                raise o.error("expected (duration MIN MAX), (planner-duration S), (may-fail), "
                              "(pending-timeout S) or (timer DELAY LITERAL)")
        if duration is None:
            raise (c or a.name).error(f"{where}: the PDDL duration {a.duration} is not whole "
                                      "seconds; give (duration MIN MAX) in the scenario")
        return ActionSpec(a.name.text, tuple((v.text.lower(), t) for v, t in a.params), conds,
                          tuple(effects), duration, pddl, may_fail, timeout, tuple(timers))

    def _seconds(self, n: Sx) -> float:
        try:
            v = float(n.text)
        except ValueError:
            raise n.error(f"expected a number of seconds, got '{to_text(n)}'") from None
        if v < 0 or n.is_list:
            raise n.error(f"expected a duration >= 0, got {n.text}")
        return v

    # ---------------------------------------------------------------- goal classes
    def _goal_classes(self, promises: bool) -> list[GoalClassSpec]:
        self._structure()
        out, seen = [], {}
        for c in self._all("goal-class"):
            n = _name(c, "goal-class")
            if n.text in seen:
                raise n.error(f"duplicate goal class '{n.text}' (first at line "
                              f"{seen[n.text].line})")
            seen[n.text] = n
            self.positions[f"goal-class {n.text}"] = n
            g = self._goal_class(c, n.text)
            out.append(g if promises else _no_lookahead(g))
        if not out:
            raise (self.clauses[0] if self.clauses else None).error(
                "expected at least one (goal-class NAME ...) clause")
        return out

    def _structure(self) -> None:
        c = self.first.get("structure")
        if c is None:
            return
        m = c.items[1] if len(c.items) == 2 else c
        ok = (m.head == "maintain" and len(m.items) >= 2 and m.items[-1].head == "try-all"
              and len(m.items[-1].items) == 1)
        if not ok:
            raise m.error("expected (structure (maintain NAME [(frequency S)] (try-all))): the "
                          "executive models one MAINTAIN over a TRY-ALL of the goal classes "
                          "(docs/cx.md)")
        for o in m.items[2:-1]:
            if o.head != "frequency" or len(o.items) != 2:
                raise o.error("expected (frequency SECONDS)")
            self.frequency = self._count(o, "a frequency in seconds")

    def _goal_class(self, c: Sx, name: str) -> GoalClassSpec:
        where = f"goal class {name}"
        opts: dict[str, list[Sx]] = {}
        allowed = ("family", "parameters", "fixed", "formulated-by", "bindings", "precondition",
                   "objective", "lookahead", "resources", "promise", "plan",
                   "expand-with-planner", "priority")
        for o in c.items[2:]:
            if not o.is_list or o.head not in allowed:
                raise o.error(f"expected one of ({'), ('.join(allowed)}) in {where}")
            if o.head not in ("promise", "plan") and o.head in opts:
                raise o.error(f"duplicate clause '{o.head}' in {where}")
            opts.setdefault(o.head, []).append(o)
        one = {k: v[0] for k, v in opts.items()}
        params: list[tuple[str, str]] = []
        scope: dict[str, str] = {}
        if "parameters" in one:
            for v, t in typed_list(one["parameters"], list(one["parameters"].items[1:]), True):
                if t not in self.objects and t != "object":
                    raise v.error(f"unknown type '{t}' for {v.text} in {where}")
                if v.text.lower() in scope:
                    raise v.error(f"duplicate parameter {v.text} in {where}")
                scope[v.text.lower()] = t
                params.append((v.text.lower(), t))
        family = name
        if "family" in one:
            if len(one["family"].items) != 2 or one["family"].items[1].is_list:
                raise one["family"].error("expected (family NAME)")
            family = one["family"].items[1].text
        fixed = []
        for f in (one["fixed"].items[1:] if "fixed" in one else ()):
            if not f.is_list or len(f.items) != 2:
                raise f.error("expected (?param OBJECT)")
            var = self.term(f.items[0], scope, None, where)
            fixed.append((var, self.term(f.items[1], {}, scope.get(var), where)))
        robot: str | None = "?r" if "?r" in scope else None
        if "formulated-by" in one:
            fb = one["formulated-by"]
            if len(fb.items) != 2:
                raise fb.error("expected (formulated-by ?param) or (formulated-by any)")
            robot = (None if fb.items[1].text == "any"
                     else self.term(fb.items[1], scope, None, where))
        pre = self._formula_clause("precondition", scope, True, c, where)
        obj = self._formula_clause("objective", scope, False, c, where)
        bind = self._formula_clause("bindings", scope, False, c, where)
        la = self._count(one["lookahead"], "a lookahead in seconds") if "lookahead" in one else 0
        resources = tuple(self._resource(r, scope, where)
                          for r in (one["resources"].items[1:] if "resources" in one else ()))
        proms = tuple(self._promise(p, scope, where) for p in opts.get("promise", ()))
        for i, p in enumerate(opts.get("promise", ())):
            self.positions[f"promise {name} {i}"] = p
        plans = tuple(self._plan(p, scope, where) for p in opts.get("plan", ()))
        if not plans and "expand-with-planner" not in one:
            raise c.error(f"expected (plan ...) entries or (expand-with-planner) in {where}")
        prio = 10.0
        if "priority" in one:
            prio = self._seconds(one["priority"].items[1]) if len(one["priority"].items) == 2 else 0
        return GoalClassSpec(name, family, tuple(params), pre, obj, la, resources, proms, plans,
                             tuple(fixed), robot, bind, prio)

    def _resource(self, r: Sx, scope: Mapping[str, str], where: str) -> str:
        t = self.term(r, scope, None, where)
        fixed_ok = t in self.resources
        type_ok = t.startswith("?") and set(self.objects.get(scope[t], ())) <= self.resources
        if not (fixed_ok or type_ok):
            raise r.error(f"undeclared resource {t} in {where}: add its type or the object to "
                          "the (resources ...) clause")
        return t

    def _promise(self, p: Sx, scope: Mapping[str, str], where: str) -> PromiseSpec:
        if len(p.items) < 2:
            raise p.error("expected (promise LITERAL (offset N) [(do-not-invalidate)])")
        pos, (pred, terms) = self.literal(p.items[1], scope, f"{where} promise")
        offset, dni = None, False
        for o in p.items[2:]:
            if o.head == "offset" and len(o.items) == 2:
                if o.items[1].is_list or not INT.match(o.items[1].text):
                    raise o.items[1].error(f"non-integer offset '{to_text(o.items[1])}': expected "
                                           "whole seconds after the goal's dispatch")
                offset = int(o.items[1].text)
                if offset < 0:
                    raise o.items[1].error(f"expected an offset >= 0, got {offset}")
            elif o.head == "do-not-invalidate" and len(o.items) == 1:
                dni = True
            else:
                raise o.error("expected (offset N) or (do-not-invalidate)")
        if offset is None:
            raise p.error(f"expected (offset N) in the promise of {where}")
        return PromiseSpec(pred, terms, not pos, offset, dni)

    def _plan(self, p: Sx, scope: Mapping[str, str], where: str) -> PlanSpec:
        when, steps = None, []
        for s in p.items[1:]:
            if s.head == "when":
                if len(s.items) != 2:
                    raise s.error("expected (when FORMULA)")
                when = self.formula(s.items[1], scope, f"{where} plan")
                continue
            if not s.is_list or not s.items or s.items[0].is_list:
                raise s.error("expected a step (action term...)")
            act = s.items[0].text
            if act not in self.dom.actions:
                raise s.items[0].error(f"plan action '{act}' is not in the domain; it declares: "
                                       f"{', '.join(self.dom.actions)}")
            want = [t for _, t in self.dom.actions[act].params]
            if len(s.items) - 1 != len(want):
                raise s.error(f"wrong arity: action {act} takes {len(want)} argument(s), got "
                              f"{len(s.items) - 1}")
            steps.append((act, tuple(self.term(t, scope, w, f"{where} plan")
                                     for t, w in zip(s.items[1:], want))))
        if not steps:
            raise p.error(f"expected at least one step in the plan of {where}")
        return PlanSpec(tuple(steps), when)

    # ---------------------------------------------------------------- options
    def _options(self) -> Options:
        c = self.first.get("options")
        kw: dict[str, object] = {}
        if getattr(self, "frequency", None) is not None:
            kw["reformulate_after"] = self.frequency
        for o in (c.items[1:] if c is not None else ()):
            h = o.head
            if h == "semantics" and len(o.items) == 2 and o.items[1].text in ("cx", "paper"):
                kw["semantics"] = o.items[1].text
            elif h in ("replicate-promises", "promise-resources", "til-planning") \
                    and len(o.items) == 2 \
                    and o.items[1].text in ("yes", "no"):
                kw[h.replace("-", "_")] = o.items[1].text == "yes"
            elif h == "locks" and len(o.items) == 2 and o.items[1].text in ("per-mutex", "atomic"):
                kw["locks"] = o.items[1].text
            elif h == "promise-expiry" and len(o.items) == 2 \
                    and o.items[1].text in ("by-promiser", "global"):
                kw["promise_expiry"] = o.items[1].text
            elif h == "latency":
                kw["latency"] = self._count(o, "a latency in seconds")
            elif h == "pending-timeout" and len(o.items) == 2:
                kw["pending_timeout"] = (None if o.items[1].text == "none" else
                                         self._count(o, "a pending timeout in seconds"))
            elif h == "planted-bug":
                for b in o.items[1:]:
                    if b.text not in BUGS:
                        raise b.error(f"unknown planted bug '{b.text}'; expected one of "
                                      f"{', '.join(BUGS)}")
                    kw["bug_" + b.text.replace("-", "_")] = True
            else:
                raise o.error("expected (semantics cx|paper), (replicate-promises yes|no), "
                              "(promise-resources yes|no), (til-planning yes|no), "
                              "(locks per-mutex|atomic), "
                              "(promise-expiry by-promiser|global), (pending-timeout S|none), "
                              "(latency S) or (planted-bug NAME...)")
        return Options(**kw)


def replace_items(node: Sx, items: tuple[Sx, ...]) -> Sx:
    from dataclasses import replace
    return replace(node, items=items)


def _no_lookahead(g: GoalClassSpec) -> GoalClassSpec:
    from dataclasses import replace
    return replace(g, lookahead=0)


def _head_forms(path: str) -> tuple[Sx, list[str]]:
    """The scenario form of a file and the files it names (itself, extends, domain, problem),
    without checking anything else."""
    top = _scenario_form(read_file(path, _shown(path)), _shown(path))
    files = [path]
    ext = [c for c in top.items[2:] if c.head == "extends"]
    if ext:
        files.append(_relative(path, ext[0], "extends"))
    return top, files


def parameter_names(path: str) -> frozenset[str]:
    """The parameters a file declares (its own, or those of the file it extends)."""
    top, files = _head_forms(path)
    forms = list(top.items[2:])
    if len(files) > 1:
        forms += list(_scenario_form(read_file(files[1], _shown(files[1])),
                                     _shown(files[1])).items[2:])
    return frozenset(c.items[1].text for c in forms
                     if c.head == "parameter" and len(c.items) > 1)


def files_read(path: str, parameters: Mapping[str, object] | None = None) -> list[str]:
    """Every file loading `path` reads, in order (for the hash a trace records)."""
    return list(load(path, parameters).files)
