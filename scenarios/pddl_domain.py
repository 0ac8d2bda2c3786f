"""A PDDL domain (and problem) read into what a scenario needs, every name with its position.

Reads the subset the CX's domains use: `:types` (with `- parent`), `:constants`,
`:predicates`, `:durative-action` (`at start` / `over all` / `at end` conditions, `at start`
/ `at end` effects, a constant `:duration`) and plain `:action` (precondition at start,
effects at end, duration 1).  Names keep their case, unlike unified-planning's reader, which
lower-cases them and reads a constant READY as the predicate `ready` (docs/scenario-format.md).
"""
from __future__ import annotations

from dataclasses import dataclass, field

from promisecheck.model.errors import InputError
from promisecheck.scenarios.sexpr import Sx, read_file

QUALIFIERS = {"at start": "start", "over all": "all", "at end": "end"}


@dataclass
class PAction:
    name: Sx
    params: list[tuple[Sx, str]]
    conditions: list[tuple[str, Sx]]           # (start|all|end, formula)
    effects: list[tuple[bool, bool, Sx]]        # (positive, at_start, atom)
    duration: float
    duration_node: Sx | None


@dataclass
class PDomain:
    source: str
    name: str
    types: dict[str, str] = field(default_factory=dict)          # type -> parent
    type_nodes: dict[str, Sx] = field(default_factory=dict)
    constants: dict[str, str] = field(default_factory=dict)      # object -> type
    constant_nodes: dict[str, Sx] = field(default_factory=dict)
    predicates: dict[str, tuple[str, ...]] = field(default_factory=dict)
    predicate_nodes: dict[str, Sx] = field(default_factory=dict)
    actions: dict[str, PAction] = field(default_factory=dict)
    path: str = ""                                               # the file read
    form: Sx | None = None                                       # its (define ...) form

    def is_subtype(self, t: str, of: str) -> bool:
        """`t` is `of` or below it in the type hierarchy (everything is an `object`)."""
        seen = set()
        while t not in seen:
            if t == of or of == "object":
                return True
            seen.add(t)
            t = self.types.get(t, "object")
        return False


def atoms_of(node: Sx, what: str) -> list[Sx]:
    """The items of a list node that must all be atoms (names)."""
    if not node.is_list:
        raise node.error(f"expected a list of {what}, got '{node.text}'")
    for item in node.items:
        if item.is_list:
            raise item.error(f"expected a {what[:-1] if what.endswith('s') else what}, "
                             f"got a list")
    return list(node.items)


def typed_list(node: Sx, items: list[Sx], variables: bool) -> list[tuple[Sx, str]]:
    """`a b - t c` → [(a, t), (b, t), (c, object)]; variables must start with '?'."""
    out: list[tuple[Sx, str]] = []
    pending: list[Sx] = []
    i = 0
    while i < len(items):
        it = items[i]
        if it.is_list:
            raise it.error("expected a name in a typed list, got a list")
        if it.text == "-":
            if i + 1 >= len(items) or items[i + 1].is_list or not pending:
                raise it.error("expected 'NAME... - TYPE'")
            out += [(p, items[i + 1].text) for p in pending]
            pending, i = [], i + 2
            continue
        if variables and not it.text.startswith("?"):
            raise it.error(f"expected a variable ?name, got '{it.text}'")
        pending.append(it)
        i += 1
    return out + [(p, "object") for p in pending]


def read_domain(path: str, shown: str) -> PDomain:
    """Parse the domain file; InputError at FILE:LINE:COL for anything outside the subset."""
    forms = read_file(path, shown)
    if len(forms) != 1 or forms[0].head != "define":
        where = forms[0] if forms else None
        msg = "expected one (define (domain NAME) ...) form"
        raise where.error(msg) if where else InputError(msg, source=shown, line=1, column=1)
    top = forms[0]
    head = top.items[1] if len(top.items) > 1 else top
    if head.head != "domain" or len(head.items) != 2:
        raise head.error("expected (domain NAME) after define")
    dom = PDomain(shown, head.items[1].text, path=path, form=top)
    for sec in top.items[2:]:
        _section(dom, sec)
    return dom


def _section(dom: PDomain, sec: Sx) -> None:
    kind = sec.head
    if kind == ":requirements":
        return
    if kind == ":types":
        for name, parent in typed_list(sec, list(sec.items[1:]), False):
            _unique(dom.type_nodes, name, "type")
            dom.types[name.text] = parent
        return
    if kind == ":constants":
        for name, t in typed_list(sec, list(sec.items[1:]), False):
            _unique(dom.constant_nodes, name, "constant")
            dom.constants[name.text] = t
        return
    if kind == ":predicates":
        for p in sec.items[1:]:
            if not p.head:
                raise p.error("expected a predicate (name ?x - type ...)")
            _unique(dom.predicate_nodes, p.items[0], "predicate")
            params = typed_list(p, list(p.items[1:]), True)
            dom.predicates[p.head.lower()] = tuple(t for _, t in params)
        return
    if kind in (":durative-action", ":action"):
        a = _action(sec, kind == ":durative-action")
        _unique({n: dom.actions[n].name for n in dom.actions}, a.name, "action")
        dom.actions[a.name.text] = a
        return
    raise sec.error("expected :requirements, :types, :constants, :predicates, :action or "
                    f":durative-action, got {to_head(sec)}")


def to_head(sec: Sx) -> str:
    return f"'{sec.head}'" if sec.head else "a list" if sec.is_list else f"'{sec.text}'"


def _unique(seen: dict[str, Sx], name: Sx, what: str) -> None:
    if name.text in seen:
        other = seen[name.text]
        raise name.error(f"duplicate {what} '{name.text}' (first declared at line {other.line})")
    seen[name.text] = name


def _keywords(sec: Sx) -> dict[str, Sx]:
    out: dict[str, Sx] = {}
    items = sec.items[2:]
    for i in range(0, len(items), 2):
        k = items[i]
        if k.is_list or not k.text.startswith(":") or i + 1 >= len(items):
            raise k.error("expected ':keyword value' pairs in an action")
        out[k.text] = items[i + 1]
    return out


def _action(sec: Sx, durative: bool) -> PAction:
    if len(sec.items) < 2 or sec.items[1].is_list:
        raise sec.error("expected the action's name")
    kw = _keywords(sec)
    params_node = kw.get(":parameters")
    if params_node is not None and not params_node.is_list:
        raise params_node.error("expected (?x - type ...)")
    params = typed_list(params_node, list(params_node.items), True) if params_node else []
    cond = kw.get(":condition" if durative else ":precondition")
    eff = kw.get(":effect")
    conditions = [c for c in _conjuncts(cond)] if cond is not None else []
    quals = [_qualified(c, durative) for c in conditions]
    effects = [_effect(e, durative) for e in _conjuncts(eff)] if eff is not None else []
    duration, dnode = 1.0, None
    if durative:
        dnode = kw.get(":duration")
        duration = _duration(dnode, sec)
    return PAction(sec.items[1], params, quals, effects, duration, dnode)


def _conjuncts(node: Sx) -> list[Sx]:
    if node.is_list and node.head == "and":
        return list(node.items[1:])
    if node.is_list and not node.items:
        return []
    return [node]


def _qualified(node: Sx, durative: bool) -> tuple[str, Sx]:
    if not durative:
        return "start", node
    items = node.items or ()
    if len(items) == 3 and not items[0].is_list and not items[1].is_list:
        q = f"{items[0].text} {items[1].text}"
        if q in QUALIFIERS:
            return QUALIFIERS[q], items[2]
    raise node.error("expected (at start F), (over all F) or (at end F)")


def _effect(node: Sx, durative: bool) -> tuple[bool, bool, Sx]:
    at_start = False
    if durative:
        items = node.items or ()
        if len(items) != 3 or items[0].text != "at" or items[1].text not in ("start", "end"):
            raise node.error("expected (at start LITERAL) or (at end LITERAL)")
        at_start, node = items[1].text == "start", items[2]
    if node.head == "not" and len(node.items) == 2:
        return False, at_start, node.items[1]
    return True, at_start, node


def _duration(node: Sx | None, sec: Sx) -> float:
    if node is None:
        raise sec.error("expected :duration (= ?duration N)")
    items = node.items or ()
    if len(items) != 3 or items[0].text != "=" or items[1].text != "?duration":
        raise node.error("expected (= ?duration N)")
    try:
        d = float(items[2].text)
    except ValueError:
        raise items[2].error(f"expected a number of seconds, got '{items[2].text}'") from None
    if d < 0:
        raise items[2].error(f"expected a duration >= 0, got {items[2].text}")
    return d


@dataclass
class PProblem:
    objects: list[tuple[Sx, str]]
    init: list[Sx]
    path: str = ""
    form: Sx | None = None


def read_problem(path: str, shown: str) -> PProblem:
    """The :objects and :init of a PDDL problem (its goal is the scenario's business)."""
    forms = read_file(path, shown)
    if len(forms) != 1 or forms[0].head != "define":
        raise InputError("expected one (define (problem NAME) ...) form", source=shown,
                         line=1, column=1)
    objects: list[tuple[Sx, str]] = []
    init: list[Sx] = []
    for sec in forms[0].items[1:]:
        if sec.head == ":objects":
            objects += typed_list(sec, list(sec.items[1:]), False)
        elif sec.head == ":init":
            init += list(sec.items[1:])
    return PProblem(objects, init, path, forms[0])
