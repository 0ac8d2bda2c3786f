"""The PDDL domain (and problem) read a second time, by unified-planning's PDDL reader, and
compared with what our reader read (issue 11; docs/scenario-format.md, "Two readers").

Our reader (`pddl_domain.py`) keeps every name's case and position; unified-planning's is
the reader the planners and the rest of the PDDL world agree on.  After ours has succeeded,
`cross_check` hands the same files to unified-planning and compares, case-insensitively,
the types and their parents, the predicates with their parameter types, the actions with
their parameters, kind and duration, and the problem's objects and initial facts.  A file
unified-planning rejects, or anything the two read differently, is an InputError at
FILE:LINE:COL of the item as our reader located it.

unified-planning 1.3 keeps one namespace for objects, predicates, actions and types, and
reads a name as a predicate before an object (the constant READY becomes the predicate
`ready`); PDDL keeps them apart.  Such objects are renamed (READY → READY-obj) in the text
unified-planning reads, the same way the planner path renames them (planning/pddl.py,
`reader_renames`), and their names are mapped back before comparing.
"""
from __future__ import annotations

import functools
import re
import warnings
from dataclasses import dataclass, field, replace
from typing import Any

from promisecheck.model.errors import InputError
from promisecheck.scenarios.pddl_domain import PDomain, PProblem
from promisecheck.scenarios.sexpr import Sx

RENAME_SUFFIX = "-obj"
_POSITION = re.compile(r"line:?\s*(\d+),\s*col:?\s*(\d+)")
_TERM_SECTIONS = (":condition", ":precondition", ":effect", ":init", ":goal")
_NAME_SECTIONS = (":constants", ":objects")
_NOT_ATOMS = ("and", "or", "not", "imply", "forall", "exists", "at", "over", "when")


@dataclass(frozen=True)
class Read:
    """What a reader read, names lower case: types → parent, predicates → parameter types,
    actions → (parameters, durative, duration bounds), objects → type, initial facts."""
    types: dict[str, str] = field(default_factory=dict)
    predicates: dict[str, tuple[str, ...]] = field(default_factory=dict)
    actions: dict[str, tuple[tuple[tuple[str, str], ...], bool, tuple[float, float] | None]] = \
        field(default_factory=dict)
    objects: dict[str, str] = field(default_factory=dict)
    init: frozenset[tuple[str, tuple[str, ...]]] = frozenset()


@dataclass(frozen=True)
class Rejected:
    """unified-planning refused the text: its message, and the offset it names (or None)."""
    message: str
    offset: int | None


@dataclass
class _Text:
    """One file as unified-planning reads it: the text with objects renamed, and each
    renaming as (offset in the file, old length, new length), in order."""
    original: str
    text: str
    edits: list[tuple[int, int, int]]


def cross_check(dom: PDomain, problem: PProblem | None) -> None:
    """Both readers read the same: else InputError at our reader's position of the item."""
    names = renames(dom, problem)
    d = _renamed(dom.path, dom.form, names)
    p = _with_goal(_renamed(problem.path, problem.form, names), problem.form) \
        if problem is not None else None
    got = up_read(d.text, p.text if p is not None else None)
    if isinstance(got, Rejected):
        raise _rejection(dom, problem, d, p, got)
    theirs = _mapped(got, {new: old for old, new in names.items()})
    for message, node in disagreements(our_read(dom, problem), theirs, dom, problem):
        raise node.error(message)


def renames(dom: PDomain, problem: PProblem | None) -> dict[str, str]:
    """Objects (constants and problem objects, lower case) whose name is also a predicate,
    action or type name, which unified-planning's one namespace cannot hold, each with a
    fresh name (ready → ready-obj)."""
    taken = set(dom.predicates) | {a.lower() for a in dom.actions}
    taken |= {t.lower() for t in dom.types} | {"object"}
    names = {c.lower() for c in dom.constants}
    names |= {o.text.lower() for o, _ in (problem.objects if problem else ())}
    out: dict[str, str] = {}
    for n in sorted(names & taken):
        new = n + RENAME_SUFFIX
        while new in taken | names | set(out.values()):
            new += RENAME_SUFFIX
        out[n] = new
    return out


# ------------------------------------------------------------------ the text unified-planning reads
def _renamed(path: str, form: Sx | None, names: dict[str, str]) -> _Text:
    """The file's text, tabs as spaces (unified-planning's parser would expand them, moving
    columns), each object token of `names` renamed."""
    with open(path, encoding="utf-8") as fh:
        original = fh.read()
    text = original.replace("\t", " ")
    clash = frozenset(names)
    nodes = sorted(_object_tokens(form, clash) if form is not None and clash else [],
                   key=lambda n: (n.line, n.column))
    starts = _line_starts(original)
    edits, pieces, at = [], [], 0
    for n in nodes:
        off = starts[n.line - 1] + n.column - 1
        token = n.text + names[n.text.lower()][len(n.text):]
        pieces += [text[at:off], token]
        edits.append((off, len(n.text), len(token)))
        at = off + len(n.text)
    return _Text(original, "".join(pieces) + text[at:], edits)


def _with_goal(t: _Text, form: Sx | None) -> _Text:
    """A problem without :goal (ours is read for its objects and initial state only) gets an
    empty one, which unified-planning's reader requires, before its last parenthesis."""
    if form is None or any(sec.head == ":goal" for sec in form.items or ()):
        return t
    end = t.text.rfind(")")
    return _Text(t.original, t.text[:end] + " (:goal (and))" + t.text[end:], t.edits)


def _object_tokens(form: Sx, clash: frozenset[str]) -> list[Sx]:
    """The atoms of `form` that name an object in `clash`: names in :constants/:objects
    (not the types after '-'), and arguments of atoms in conditions, effects, :init, :goal."""
    out: list[Sx] = []
    for sec in form.items or ():
        if sec.head in _NAME_SECTIONS:
            items = list(sec.items[1:])
            out += [x for i, x in enumerate(items) if not x.is_list and x.text.lower() in clash
                    and (i == 0 or items[i - 1].text != "-")]
        elif sec.is_list and sec.head in (":durative-action", ":action"):
            items = list(sec.items)
            for i, x in enumerate(items[:-1]):
                if not x.is_list and x.text in _TERM_SECTIONS:
                    out += _arguments(items[i + 1], clash)
        elif sec.head in _TERM_SECTIONS:
            for x in sec.items[1:]:
                out += _arguments(x, clash)
    return out


def _arguments(node: Sx, clash: frozenset[str]) -> list[Sx]:
    """Arguments in `clash` of the atoms in `node` (not of connectives, qualifiers or a
    quantifier's variable list)."""
    if not node.is_list:
        return []
    head = (node.head or "").lower()
    atom = head and head not in _NOT_ATOMS and not head.startswith("?")
    out = [x for x in node.items[1:] if atom and not x.is_list and x.text.lower() in clash]
    for x in node.items:
        out += _arguments(x, clash)
    return out


def _line_starts(text: str) -> list[int]:
    starts = [0]
    for i, ch in enumerate(text):
        if ch == "\n":
            starts.append(i + 1)
    return starts


# ------------------------------------------------------------------ unified-planning's reading
@functools.lru_cache(maxsize=32)
def up_read(domain: str, problem: str | None) -> Read | Rejected:
    """What unified-planning's PDDLReader reads from the texts, or why it refuses them (any
    exception: the reader is not ours).  Cached: a scenario file is often loaded many times
    in one process."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            prob = _reader().parse_problem_string(domain, problem)
        return _read_of(prob)
    except Exception as exc:   # noqa: BLE001 - unified-planning raises many kinds
        return Rejected(" ".join(str(exc).split()) or type(exc).__name__, None)


@functools.cache
def _reader() -> Any:
    from unified_planning.io import PDDLReader
    return PDDLReader(environment=_environment())


def _environment() -> Any:
    """A unified-planning environment for reading only.  `Environment()` also builds the
    planner factory, whose import (unified_planning.engines, ConfigSpace) takes over a second;
    the reader needs only the expression and type machinery, so with unified-planning 1.3 the
    environment is assembled without it.  Other versions get a full `Environment()`."""
    from unified_planning.environment import Environment
    try:
        import unified_planning.model as um
        import unified_planning.model.type_manager as tm
        import unified_planning.model.walkers as walkers
        env = Environment.__new__(Environment)
        env._type_manager = tm.TypeManager()
        env._factory = None
        env._tc = walkers.TypeChecker(env)
        env._expression_manager = um.ExpressionManager(env)
        env._free_vars_oracle = um.FreeVarsOracle()
        env._simplifier = walkers.Simplifier(env)
        env._substituter = walkers.Substituter(env)
        env._free_vars_extractor = walkers.FreeVarsExtractor()
        env._names_extractor = walkers.NamesExtractor()
        env._credits_stream = None
        env._error_used_name = True
        env.expression_manager   # every attribute the properties read is there
        return env
    except (ImportError, AttributeError, TypeError):  # pragma: no cover - another version
        env = Environment()
        env.credits_stream = None
        return env


def _read_of(prob: Any) -> Read:
    from unified_planning.model import DurativeAction
    out = Read()
    for t in prob.user_types:
        out.types[t.name.lower()] = t.father.name.lower() if t.father is not None else "object"
    for f in prob.fluents:
        out.predicates[f.name.lower()] = tuple(_type(x.type) for x in f.signature)
    for a in prob.actions:
        params = tuple((x.name.lower(), _type(x.type)) for x in a.parameters)
        if isinstance(a, DurativeAction):
            d = a.duration
            bounds = (_number(d.lower), _number(d.upper))
            out.actions[a.name.lower()] = (params, True, bounds)
        else:
            out.actions[a.name.lower()] = (params, False, None)
    for o in prob.all_objects:
        out.objects[o.name.lower()] = _type(o.type)
    facts = set()
    for k, v in prob.explicit_initial_values.items():
        if v.is_true():
            facts.add((k.fluent().name.lower(), tuple(str(x).lower() for x in k.args)))
    return replace(out, init=frozenset(facts))


def _type(t: Any) -> str:
    return t.name.lower() if getattr(t, "name", None) else str(t).lower()


def _number(x: Any) -> float:
    return float(x.constant_value()) if x.is_constant() else float("nan")


def _mapped(r: Read, back: dict[str, str]) -> Read:
    """unified-planning's reading with the renamed objects' names mapped back."""
    if not back:
        return r
    objects = {back.get(o, o): t for o, t in r.objects.items()}
    init = frozenset((p, tuple(back.get(a, a) for a in args)) for p, args in r.init)
    return replace(r, objects=objects, init=init)


# ------------------------------------------------------------------ our reading, compared
def our_read(dom: PDomain, problem: PProblem | None) -> Read:
    """What our reader read, in the same form (lower case)."""
    out = Read()
    for t, parent in dom.types.items():
        out.types[t.lower()] = parent.lower()
    for p, types in dom.predicates.items():
        out.predicates[p.lower()] = tuple(t.lower() for t in types)
    for a in dom.actions.values():
        params = tuple((n.text.lower().lstrip("?"), t.lower()) for n, t in a.params)
        durative = a.duration_node is not None
        out.actions[a.name.text.lower()] = (params, durative,
                                            (a.duration, a.duration) if durative else None)
    for c, t in dom.constants.items():
        out.objects[c.lower()] = t.lower()
    init = set()
    if problem is not None:
        for o, t in problem.objects:
            out.objects[o.text.lower()] = t.lower()
        for n in problem.init:
            if n.is_list and n.head:
                init.add((n.head.lower(), tuple(x.text.lower() for x in n.items[1:])))
    return replace(out, init=frozenset(init))


def disagreements(ours: Read, theirs: Read, dom: PDomain, problem: PProblem | None
                  ) -> list[tuple[str, Sx]]:
    """Every item the readers read differently, with our reader's node for it."""
    at = _Positions(dom, problem)
    out: list[tuple[str, Sx]] = []
    for kind, a, b in (("type", ours.types, theirs.types),
                       ("predicate", ours.predicates, theirs.predicates),
                       ("action", ours.actions, theirs.actions),
                       ("object", ours.objects, theirs.objects)):
        implicit = {"object"} if kind == "type" else set()
        for name in sorted(set(a) | set(b)):
            if name in implicit:
                continue
            if name not in b:
                out.append((f"unified-planning's PDDL reader does not read {kind} '{name}'; "
                            f"expected both readers to agree", at.of(kind, name)))
            elif name not in a:
                out.append((f"unified-planning's PDDL reader reads a {kind} '{name}' that "
                            f"promisecheck's reader does not; expected both readers to agree",
                            at.top(kind)))
            elif a[name] != b[name]:
                out.append((f"{kind} '{name}': unified-planning's PDDL reader reads "
                            f"{_shown(kind, b[name])}, promisecheck's reader "
                            f"{_shown(kind, a[name])}; expected both readers to agree",
                            at.duration(name) if kind == "action" and a[name][:2] == b[name][:2]
                            else at.of(kind, name)))
    for fact in sorted(ours.init ^ theirs.init):
        side = "does not read" if fact in ours.init else "reads"
        out.append((f"unified-planning's PDDL reader {side} the initial fact "
                    f"({' '.join((fact[0], *fact[1]))}); expected both readers to agree",
                    at.fact(fact)))
    return out


def _shown(kind: str, value: object) -> str:
    if kind == "predicate":
        return "(" + " ".join(value) + ")"
    if kind == "action":
        params, durative, bounds = value
        ps = " ".join(f"?{n} - {t}" for n, t in params)
        how = "an instantaneous action" if not durative else (
            f"a durative action of duration {bounds[0]:g}" if bounds[0] == bounds[1]
            else f"a durative action of duration {bounds[0]:g}..{bounds[1]:g}")
        return f"{how} with parameters ({ps})"
    return f"'{value}'"


class _Positions:
    """Our reader's node for an item (lower-case name; of names that differ only in case,
    the last, which our reader's tables keep), or the file's (define ...) form."""

    def __init__(self, dom: PDomain, problem: PProblem | None) -> None:
        self.dom, self.problem = dom, problem
        self.nodes: dict[tuple[str, str], Sx] = {}
        for kind, table in (("type", dom.type_nodes), ("predicate", dom.predicate_nodes),
                            ("object", dom.constant_nodes)):
            for name, node in table.items():
                self.nodes[(kind, name.lower())] = node
        for a in dom.actions.values():
            self.nodes[("action", a.name.text.lower())] = a.name
        for o, _ in (problem.objects if problem else ()):
            self.nodes[("object", o.text.lower())] = o

    def of(self, kind: str, name: str) -> Sx:
        return self.nodes.get((kind, name)) or self.top(kind)

    def duration(self, action: str) -> Sx:
        a = next((a for a in self.dom.actions.values() if a.name.text.lower() == action), None)
        return (a.duration_node or a.name) if a is not None else self.top("action")

    def top(self, kind: str) -> Sx:
        if kind == "object" and self.problem is not None and self.problem.form is not None:
            return self.problem.form
        return self.dom.form

    def fact(self, fact: tuple[str, tuple[str, ...]]) -> Sx:
        for n in (self.problem.init if self.problem else ()):
            if n.is_list and n.head and (n.head.lower(),
                                         tuple(x.text.lower() for x in n.items[1:])) == fact:
                return n
        return self.top("object")


# ------------------------------------------------------------------ a refusal, located
def _rejection(dom: PDomain, problem: PProblem | None, d: _Text, p: _Text | None,
               got: Rejected) -> InputError:
    """InputError for a text unified-planning refuses: at the position its message names
    (in the domain if the domain alone is refused, else in the problem), else at the item
    its message names, else at the (define ...) form."""
    in_domain = p is None or isinstance(up_read(d.text, None), Rejected)
    text, form = (d, dom.form) if in_domain else (p, problem.form)
    message = f"unified-planning's PDDL reader rejects this: {_without_position(got.message)}"
    m = _POSITION.search(got.message)
    if m:
        line, col = _original_position(text, int(m.group(1)), int(m.group(2)))
        return InputError(message, source=form.source, line=line, column=col)
    node = _named_item(dom, problem, got.message) if in_domain else None
    return (node or form).error(message)


_ABOUT_FLAG = ("Different elements of a problem can have the same name if the environment "
               "flag error_used_name is disabled.")


def _without_position(message: str) -> str:
    """The message without its position (given as FILE:LINE:COL instead) and without the
    advice about an environment flag the user cannot set."""
    cut = re.split(r"\s*(?:Error from|From) line|\s*\(at char \d+\)", message)[0]
    cut = cut.replace(_ABOUT_FLAG, "").strip()
    return cut.rstrip(" .") or message


def _original_position(t: _Text, line: int, col: int) -> tuple[int, int]:
    """A line and column unified-planning names in the renamed text, in the original file
    (inside a renamed token: the token's start)."""
    starts = _line_starts(t.text)
    off = starts[max(1, min(line, len(starts))) - 1] + max(col, 1) - 1
    delta = 0
    for start, old, new in t.edits:
        if off < start + delta:
            break
        if off < start + delta + new:
            delta = off - start
            break
        delta += new - old
    off = min(max(off - delta, 0), max(len(t.original) - 1, 0))
    ostarts = _line_starts(t.original)
    ln = max(i for i, s in enumerate(ostarts) if s <= off) + 1
    return ln, off - ostarts[ln - 1] + 1


def _named_item(dom: PDomain, problem: PProblem | None, message: str) -> Sx | None:
    """The first item (predicate, action, type, constant) whose name the message quotes."""
    words = set(re.findall(r"[A-Za-z0-9_?-]+", message.lower()))
    at = _Positions(dom, problem)
    for (_, name), node in sorted(at.nodes.items(), key=lambda kv: (kv[1].line, kv[1].column)):
        if name in words:
            return node
    return None
