"""PDDL goal formulas: parsing, grounding, truth, and the promise times From/Until.

Names are case-insensitive in PDDL and are normalised on input: predicate, type and variable
names to lower case (``machine-in-state``, ``robot``, ``?m``), object names to upper case
(``MACHINE1``), as ``xenonite.md`` writes them.

Promise times follow docs/cx.md §5. ``"cx"`` is what the CLIPS Executive computes
(docs/cx.md §5.2, §5.3; the history-dependent §5.4 is :class:`CxTracker`), ``"paper"`` is the paper's
definition, extended to the whole formula language. A time of ``None`` is the code's −1 and
the paper's ∞. Goal lists are empty whenever their time is ``None``.
"""
from __future__ import annotations

import itertools
import re
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import AbstractSet, Iterable, Literal, Mapping, NoReturn, Sequence

from promisecheck.model.errors import InputError

Atom = tuple[str, tuple[str, ...]]
"""A ground literal without sign: (lower-case predicate, upper-case object names)."""
Pos = tuple[int, int]
"""(line, column), both counted from 1."""
Semantics = Literal["cx", "paper"]
SEMANTICS: tuple[Semantics, ...] = ("cx", "paper")

_NAME = re.compile(r"[A-Za-z][A-Za-z0-9_\-]*")
_VAR = re.compile(r"\?[A-Za-z][A-Za-z0-9_\-]*")
_EMPTY: Mapping[str, str] = MappingProxyType({})


def make_atom(predicate: str, args: Iterable[str] = ()) -> Atom:
    """The normalised atom: predicate in lower case, arguments in upper case."""
    return (predicate.lower(), tuple(a.upper() for a in args))


# --- formulas -------------------------------------------------------------------------------

@dataclass(frozen=True)
class Pred:
    """``(name term ...)``; a term is a variable ``?x`` or an object name."""
    name: str
    terms: tuple[str, ...]
    at: Pos | None = field(default=None, compare=False, repr=False)


@dataclass(frozen=True)
class Equals:
    """``(= a b)`` over two terms."""
    a: str
    b: str
    at: Pos | None = field(default=None, compare=False, repr=False)


@dataclass(frozen=True)
class Not:
    """``(not child)``."""
    child: Formula


@dataclass(frozen=True)
class And:
    """``(and child ...)``; ``(and)`` is true."""
    children: tuple[Formula, ...]


@dataclass(frozen=True)
class Or:
    """``(or child ...)``; ``(or)`` is false."""
    children: tuple[Formula, ...]


@dataclass(frozen=True)
class Imply:
    """``(imply a b)``."""
    a: Formula
    b: Formula


@dataclass(frozen=True)
class Forall:
    """``(forall (?x - type ...) body)``; params are (variable, type) pairs."""
    params: tuple[tuple[str, str], ...]
    body: Formula
    at: Pos | None = field(default=None, compare=False, repr=False)


@dataclass(frozen=True)
class Exists:
    """``(exists (?x - type ...) body)``; params are (variable, type) pairs."""
    params: tuple[tuple[str, str], ...]
    body: Formula
    at: Pos | None = field(default=None, compare=False, repr=False)


Formula = And | Or | Not | Imply | Pred | Equals | Forall | Exists


# --- parsing --------------------------------------------------------------------------------

_TOKEN = re.compile(r"\s+|;[^\n]*|[()]|[^\s();]+")
_CONNECTIVES = "and, or, not, imply, exists, forall, = or a predicate name"
_UNKNOWN = {
    "implies": "did you mean 'imply'?", "exist": "did you mean 'exists'?",
    "all": "did you mean 'forall'?", "when": "conditional effects are not formulas",
    **{word: f"expected {_CONNECTIVES}" for word in (
        "either", "preference", "xor", "iff", "sometime", "always", "within", "at-most-once",
        "sometime-after", "sometime-before", "always-within", "hold-during", "hold-after")},
}
_QUALIFIERS = {"at": ("start", "end"), "over": ("all",)}


@dataclass(frozen=True)
class _Token:
    text: str
    at: Pos


def _position(line: int, column: int, row: int, offset: int) -> Pos:
    """The position of ``offset`` characters into row ``row`` of a text starting at line:column."""
    return (line + row, offset + (column if row == 0 else 1))


def _tokenize(text: str, line: int, column: int) -> tuple[list[_Token], Pos]:
    """'(', ')' and names with their positions, without blanks and ';' comments; and the end."""
    tokens: list[_Token] = []
    row, row_start = 0, 0
    for match in _TOKEN.finditer(text):
        piece = match.group()
        if not piece.isspace() and not piece.startswith(";"):
            tokens.append(_Token(piece, _position(line, column, row, match.start() - row_start)))
        if "\n" in piece:
            row += piece.count("\n")
            row_start = match.start() + piece.rindex("\n") + 1
    return tokens, _position(line, column, row, len(text) - row_start)


class _Parser:
    """Recursive descent over the tokens of one formula."""

    def __init__(self, tokens: list[_Token], end: Pos, source: str) -> None:
        self._tokens = tokens
        self._i = 0
        self._end = end
        self._source = source

    def fail(self, at: Pos, message: str) -> NoReturn:
        raise InputError(message, source=self._source, line=at[0], column=at[1])

    def peek(self, ahead: int = 0) -> _Token | None:
        i = self._i + ahead
        return self._tokens[i] if i < len(self._tokens) else None

    def take(self, expected: str, opened: _Token | None) -> _Token:
        """The next token; at the end, an error naming the innermost unclosed '('."""
        token = self.peek()
        if token is None and opened is None:
            self.fail(self._end, f"expected {expected}, got end of input")
        if token is None:
            self.fail(opened.at, "unbalanced parentheses: this '(' is never closed "
                                 f"(expected {expected} or ')', got end of input)")
        self._i += 1
        return token

    def whole(self) -> Formula:
        formula = self.formula(None)
        extra = self.peek()
        if extra is not None:
            hint = " (unbalanced parentheses)" if extra.text == ")" else ""
            self.fail(extra.at, "expected end of input after the formula, "
                                f"got {extra.text!r}{hint}")
        return formula

    def formula(self, opened: _Token | None) -> Formula:
        token = self.take("a formula", opened)
        if token.text != "(":
            hint = " (unbalanced parentheses)" if token.text == ")" else \
                f" (write ({token.text}) for a predicate without arguments)"
            self.fail(token.at, f"expected '(' to start a formula, got {token.text!r}{hint}")
        head = self.take("a connective or predicate name", token)
        if head.text in "()":
            self.fail(head.at, f"expected {_CONNECTIVES} after '(', got {head.text!r}")
        return self.compound(token, head)

    def compound(self, opened: _Token, head: _Token) -> Formula:
        name = head.text.lower()
        if name in ("and", "or"):
            return (And if name == "and" else Or)(self.formulas(opened))
        if name == "not":
            return Not(*self.exactly(opened, "'not' takes exactly 1 formula", 1))
        if name == "imply":
            return Imply(*self.exactly(opened, "'imply' takes exactly 2 formulas", 2))
        if name in ("exists", "forall"):
            return self.quantifier(opened, name)
        if name == "=":
            return self.equals(opened)
        qualified = self.qualifier(opened, name)
        return qualified if qualified is not None else self.predicate(opened, head, name)

    def formulas(self, opened: _Token) -> tuple[Formula, ...]:
        children: list[Formula] = []
        while (token := self.peek()) is None or token.text != ")":
            if token is None:
                self.take("a formula", opened)
            children.append(self.formula(opened))
        self._i += 1
        return tuple(children)

    def exactly(self, opened: _Token, rule: str, count: int) -> tuple[Formula, ...]:
        children = self.formulas(opened)
        if len(children) != count:
            self.fail(opened.at, f"{rule}, got {len(children)}")
        return children

    def predicate(self, opened: _Token, head: _Token, name: str) -> Pred:
        if name in _UNKNOWN or not _NAME.fullmatch(name):
            hint = _UNKNOWN.get(name, f"expected {_CONNECTIVES}")
            self.fail(head.at, f"unknown connective {head.text!r}; {hint}")
        return Pred(name, self.terms(opened), at=opened.at)

    def terms(self, opened: _Token) -> tuple[str, ...]:
        terms: list[str] = []
        while (token := self.take("a term", opened)).text != ")":
            terms.append(self.term(token))
        return tuple(terms)

    def term(self, token: _Token) -> str:
        if _VAR.fullmatch(token.text):
            return token.text.lower()
        if _NAME.fullmatch(token.text):
            return token.text.upper()
        self.fail(token.at, f"expected a term (a ?variable or an object name), got {token.text!r}")

    def equals(self, opened: _Token) -> Equals:
        terms = self.terms(opened)
        if len(terms) != 2:
            self.fail(opened.at, f"'=' takes exactly 2 terms, got {len(terms)}")
        return Equals(terms[0], terms[1], at=opened.at)

    def qualifier(self, opened: _Token, name: str) -> Formula | None:
        """``(at start φ)``, ``(at end φ)``, ``(over all φ)`` are φ (docs/cx.md §5.1); else None."""
        word, after = self.peek(), self.peek(1)
        if word is None or after is None or after.text != "(" \
                or word.text.lower() not in _QUALIFIERS.get(name, ()):
            return None
        self._i += 1
        rule = f"'{name} {word.text.lower()}' takes exactly 1 formula"
        return self.exactly(opened, rule, 1)[0]

    def quantifier(self, opened: _Token, name: str) -> Formula:
        params = self.take("a parameter list", opened)
        if params.text != "(":
            self.fail(params.at, f"expected a parameter list '(?x - type ...)' after '{name}', "
                                 f"got {params.text!r}")
        declared = self.parameters(params)
        rule = f"'{name}' takes a parameter list and exactly 1 formula"
        body = self.exactly(opened, rule, 1)[0]
        return (Exists if name == "exists" else Forall)(declared, body, at=opened.at)

    def parameters(self, opened: _Token) -> tuple[tuple[str, str], ...]:
        """A typed list ``?x ?y - t ?z``; variables without a type are of type ``object``."""
        params: list[tuple[str, str]] = []
        pending: list[str] = []
        while (token := self.take("a variable, '- type' or ')'", opened)).text != ")":
            if token.text == "-":
                kind = self.type_name(token, pending, opened)
                params += [(v, kind) for v in pending]
                pending = []
            else:
                pending.append(self.variable(token, [v for v, _ in params] + pending))
        if not params and not pending:
            self.fail(opened.at, "expected at least one variable in the parameter list")
        return tuple(params + [(v, "object") for v in pending])

    def type_name(self, dash: _Token, pending: list[str], opened: _Token) -> str:
        if not pending:
            self.fail(dash.at, "expected a variable before '- type'")
        token = self.take("a type name after '-'", opened)
        if not _NAME.fullmatch(token.text):
            hint = " (either-types are not supported)" if token.text == "(" else ""
            self.fail(token.at, f"expected a type name after '-', got {token.text!r}{hint}")
        return token.text.lower()

    def variable(self, token: _Token, seen: list[str]) -> str:
        if not _VAR.fullmatch(token.text):
            self.fail(token.at, f"expected a variable (?name) in the parameter list, "
                                f"got {token.text!r}")
        if token.text.lower() in seen:
            self.fail(token.at, f"variable {token.text.lower()} is declared twice")
        return token.text.lower()


def parse_formula(text: str, *, source: str = "<formula>", line: int = 1,
                  column: int = 1) -> Formula:
    """Parse one PDDL formula; error positions count as if the text began at line:column."""
    tokens, end = _tokenize(text, line, column)
    try:
        return _Parser(tokens, end, source).whole()
    except RecursionError:
        raise InputError("formula nested too deeply", source=source, line=line,
                         column=column) from None


def to_pddl(f: Formula) -> str:
    """The formula as PDDL text; ``parse_formula(to_pddl(f)) == f``."""
    match f:
        case Pred(name, terms):
            return "(" + " ".join((name,) + terms) + ")"
        case Equals(a, b):
            return f"(= {a} {b})"
        case Not(child):
            return f"(not {to_pddl(child)})"
        case And(children) | Or(children):
            word = "and" if isinstance(f, And) else "or"
            return "(" + " ".join([word] + [to_pddl(c) for c in children]) + ")"
        case Imply(a, b):
            return f"(imply {to_pddl(a)} {to_pddl(b)})"
        case Forall(params, body) | Exists(params, body):
            word = "forall" if isinstance(f, Forall) else "exists"
            declared = " ".join(f"{v} - {t}" for v, t in params)
            return f"({word} ({declared}) {to_pddl(body)})"
    raise TypeError(f"not a formula: {f!r}")


# --- variables ------------------------------------------------------------------------------

def _is_var(term: str) -> bool:
    return term.startswith("?")


def free_variables(f: Formula) -> frozenset[str]:
    """The variables of f not bound by an enclosing forall/exists."""
    match f:
        case Pred(_, terms):
            return frozenset(t for t in terms if _is_var(t))
        case Equals(a, b):
            return frozenset(t for t in (a, b) if _is_var(t))
        case Not(child):
            return free_variables(child)
        case And(children) | Or(children):
            return frozenset().union(*map(free_variables, children))
        case Imply(a, b):
            return free_variables(a) | free_variables(b)
        case Forall(params, body) | Exists(params, body):
            return free_variables(body) - {v for v, _ in params}
    raise TypeError(f"not a formula: {f!r}")


def substitute(f: Formula, binding: Mapping[str, str]) -> Formula:
    """f with each free variable v in binding replaced by the object binding[v]."""
    env = {k.lower(): v.upper() for k, v in binding.items()}
    return _substitute(f, env)


def _substitute(f: Formula, env: Mapping[str, str]) -> Formula:
    match f:
        case Pred(name, terms, at):
            return Pred(name, tuple(env.get(t, t) for t in terms), at=at)
        case Equals(a, b, at):
            return Equals(env.get(a, a), env.get(b, b), at=at)
        case Not(child):
            return Not(_substitute(child, env))
        case And(children) | Or(children):
            return type(f)(tuple(_substitute(c, env) for c in children))
        case Imply(a, b):
            return Imply(_substitute(a, env), _substitute(b, env))
        case Forall(params, body, at) | Exists(params, body, at):
            inner = {k: v for k, v in env.items() if k not in {p for p, _ in params}}
            return type(f)(params, _substitute(body, inner), at=at)
    raise TypeError(f"not a formula: {f!r}")


def check_predicates(f: Formula, signatures: Mapping[str, int], *,
                     source: str = "<formula>") -> None:
    """Raise InputError unless every predicate of f is in signatures with its arity."""
    arity = {k.lower(): n for k, n in signatures.items()}
    for pred in _predicates(f):
        where = {"source": source, "line": pred.at[0] if pred.at else None,
                 "column": pred.at[1] if pred.at else None}
        if pred.name not in arity:
            known = ", ".join(sorted(arity)) or "none"
            raise InputError(f"unknown predicate {pred.name!r}; expected one of: {known}", **where)
        if len(pred.terms) != arity[pred.name]:
            raise InputError(f"predicate {pred.name} takes {arity[pred.name]} arguments, "
                             f"got {len(pred.terms)}", **where)


def _predicates(f: Formula) -> Iterable[Pred]:
    match f:
        case Pred():
            yield f
        case Not(child):
            yield from _predicates(child)
        case And(children) | Or(children):
            for child in children:
                yield from _predicates(child)
        case Imply(a, b):
            yield from _predicates(a)
            yield from _predicates(b)
        case Forall(_, body) | Exists(_, body):
            yield from _predicates(body)


# --- ground formulas ------------------------------------------------------------------------

@dataclass(frozen=True)
class GAtom:
    """A ground predicate."""
    atom: Atom


@dataclass(frozen=True)
class GEq:
    """A ground equality: true iff the two object names are the same."""
    a: str
    b: str


@dataclass(frozen=True)
class GNot:
    child: GNode


@dataclass(frozen=True)
class GAnd:
    children: tuple[GNode, ...]


@dataclass(frozen=True)
class GOr:
    children: tuple[GNode, ...]


@dataclass(frozen=True)
class GForall:
    """A forall expanded over its objects: one child per binding. Never promised under cx."""
    children: tuple[GNode, ...]


@dataclass(frozen=True)
class GExists:
    """An exists expanded over its objects: one child per binding. Never promised under cx."""
    children: tuple[GNode, ...]


GNode = GAtom | GEq | GNot | GAnd | GOr | GForall | GExists


def _domains(objects: Mapping[str, Sequence[str]], source: str) -> dict[str, tuple[str, ...]]:
    """Objects per lower-case type; ``object`` is every listed object, in first-seen order."""
    domains: dict[str, tuple[str, ...]] = {}
    for kind, names in objects.items():
        if isinstance(names, str):
            raise InputError(f"objects of type {kind!r}: expected a list of names, got a string",
                             source=source)
        key = kind.lower()
        domains[key] = tuple(dict.fromkeys(domains.get(key, ()) + tuple(n.upper() for n in names)))
    everything = itertools.chain.from_iterable(domains.values())
    domains["object"] = tuple(dict.fromkeys(everything))
    return domains


MAX_GROUND_NODES = 100_000
"""The most nodes a ground formula may have: a quantifier expands into one copy of its body per
binding, so a few parameters over a few dozen objects would otherwise exhaust time and memory."""


def ground(f: Formula, objects: Mapping[str, Sequence[str]],
           binding: Mapping[str, str] = _EMPTY, *, source: str = "<formula>",
           max_nodes: int = MAX_GROUND_NODES) -> GNode:
    """Ground f under binding; quantifiers expand over their type, (imply a b) = (or (not a) b).
    InputError, before any expansion, when the result would have more than max_nodes nodes."""
    env = {k.lower(): v.upper() for k, v in binding.items()}
    domains = _domains(objects, source)
    size = ground_size(f, domains)
    if size > max_nodes:
        at = _first_quantifier(f)
        raise InputError(f"grounding would build {size} formula nodes (each quantifier copies "
                         f"its body once per binding of its parameters); the limit is "
                         f"{max_nodes}: use fewer parameters or objects",
                         source=source, line=at[0] if at else None, column=at[1] if at else None)
    return _Grounder(domains, source).node(f, env)


def ground_size(f: Formula, domains: Mapping[str, Sequence[str]]) -> int:
    """The number of nodes `ground` builds for f; an unknown type counts as empty (grounding
    then reports it)."""
    match f:
        case Pred() | Equals():
            return 1
        case Not(child):
            return 1 + ground_size(child, domains)
        case And(children) | Or(children):
            return 1 + sum(ground_size(c, domains) for c in children)
        case Imply(a, b):
            return 2 + ground_size(a, domains) + ground_size(b, domains)
        case Forall(params, body) | Exists(params, body):
            bindings = 1
            for _, kind in params:
                bindings *= len(domains.get(kind.lower(), ()))
            return 1 + bindings * ground_size(body, domains)
    raise TypeError(f"not a formula: {f!r}")


def _first_quantifier(f: Formula) -> Pos | None:
    """Where the outermost, first quantifier of f is, if it has one."""
    match f:
        case Forall(_, _, at) | Exists(_, _, at):
            return at
        case Not(child):
            return _first_quantifier(child)
        case Imply(a, b):
            return _first_quantifier(a) or _first_quantifier(b)
        case And(children) | Or(children):
            return next((at for c in children if (at := _first_quantifier(c))), None)
    return None


@dataclass(frozen=True)
class _Grounder:
    domains: Mapping[str, tuple[str, ...]]
    source: str

    def fail(self, at: Pos | None, message: str) -> NoReturn:
        raise InputError(message, source=self.source, line=at[0] if at else None,
                         column=at[1] if at else None)

    def node(self, f: Formula, env: Mapping[str, str]) -> GNode:
        match f:
            case Pred(name, terms, at):
                return GAtom((name.lower(), tuple(self.term(t, env, at) for t in terms)))
            case Equals(a, b, at):
                return GEq(self.term(a, env, at), self.term(b, env, at))
            case Not(child):
                return GNot(self.node(child, env))
            case And(children):
                return GAnd(tuple(self.node(c, env) for c in children))
            case Or(children):
                return GOr(tuple(self.node(c, env) for c in children))
            case Imply(a, b):
                return GOr((GNot(self.node(a, env)), self.node(b, env)))
            case Forall(params, body, at) | Exists(params, body, at):
                kind = GForall if isinstance(f, Forall) else GExists
                return kind(tuple(self.node(body, env | b) for b in self.bindings(params, at)))
        raise TypeError(f"not a formula: {f!r}")

    def term(self, term: str, env: Mapping[str, str], at: Pos | None) -> str:
        if not _is_var(term):
            return term.upper()
        if term.lower() not in env:
            self.fail(at, f"unbound variable {term}: expected it to be bound by a quantifier "
                          "or by the grounding")
        return env[term.lower()]

    def bindings(self, params: tuple[tuple[str, str], ...], at: Pos | None) -> list[dict[str, str]]:
        """Every assignment of objects of the declared types to the parameters."""
        for _, kind in params:
            if kind.lower() not in self.domains:
                known = ", ".join(sorted(self.domains))
                self.fail(at, f"unknown type {kind!r}; expected one of: {known}")
        names = [v.lower() for v, _ in params]
        pools = [self.domains[kind.lower()] for _, kind in params]
        return [dict(zip(names, combo)) for combo in itertools.product(*pools)]


def atoms(g: GNode) -> frozenset[Atom]:
    """Every atom occurring in g, also under quantifiers."""
    match g:
        case GAtom(atom):
            return frozenset({atom})
        case GEq():
            return frozenset()
        case GNot(child):
            return atoms(child)
        case GAnd(cs) | GOr(cs) | GForall(cs) | GExists(cs):
            return frozenset().union(*map(atoms, cs))
    raise TypeError(f"not a ground formula: {g!r}")


def holds(g: GNode, facts: AbstractSet[Atom]) -> bool:
    """Truth of g in the closed world where exactly the atoms in facts are true."""
    match g:
        case GAtom(atom):
            return atom in facts
        case GEq(a, b):
            return a == b
        case GNot(child):
            return not holds(child, facts)
        case GAnd(cs) | GForall(cs):
            return all(holds(c, facts) for c in cs)
        case GOr(cs) | GExists(cs):
            return any(holds(c, facts) for c in cs)
    raise TypeError(f"not a ground formula: {g!r}")


# --- promise times --------------------------------------------------------------------------

@dataclass(frozen=True)
class PromiseView:
    """An active promise as a formula sees it: atom is true (false if negated) from valid_at."""
    atom: Atom
    negated: bool
    valid_at: int
    goal: str


@dataclass(frozen=True)
class Promised:
    """A node's satisfaction and its promise times; None is the code's −1 / the paper's ∞."""
    sat: bool
    from_: int | None
    until: int | None
    from_goals: tuple[str, ...] = ()
    until_goals: tuple[str, ...] = ()


_Time = tuple[int | None, tuple[str, ...]]
_NEVER: _Time = (None, ())


def _promised(sat: bool, from_: _Time, until: _Time) -> Promised:
    return Promised(sat, from_[0], until[0], from_[1], until[1])


def _from(p: Promised) -> _Time:
    return (p.from_, p.from_goals)


def _until(p: Promised) -> _Time:
    return (p.until, p.until_goals)


def _swap(p: Promised) -> Promised:
    """The negation: sat flips, From and Until change places with their goal lists."""
    return _promised(not p.sat, _until(p), _from(p))


def _first_min(times: Iterable[_Time]) -> _Time:
    """The minimum over the times that are not None; on a tie the earliest wins."""
    return min((t for t in times if t[0] is not None), key=lambda t: t[0], default=_NEVER)


@dataclass(frozen=True)
class _World:
    """Facts, the active promises per (atom, negated) in the caller's order, and now."""
    facts: AbstractSet[Atom]
    promises: Mapping[tuple[Atom, bool], tuple[_Time, ...]]
    now: int

    def best(self, atom: Atom, negated: bool) -> _Time:
        return _first_min(self.promises.get((atom, negated), ()))


def _world(relevant: AbstractSet[Atom], facts: AbstractSet[Atom],
           promises: Iterable[PromiseView], now: int) -> _World:
    """Index the promises on relevant atoms; valid-at −1 there never settles in the CX (docs/cx.md §5.2)."""
    index: dict[tuple[Atom, bool], tuple[_Time, ...]] = {}
    for p in (p for p in promises if p.atom in relevant):
        if p.valid_at < 0:
            raise ValueError(f"promise on {p.atom} with valid_at {p.valid_at}: only RESOURCES "
                             "may use −1, on a predicate the CX never settles (docs/cx.md §5.2)")
        key = (p.atom, p.negated)
        index[key] = index.get(key, ()) + ((p.valid_at, (p.goal,)),)
    return _World(facts, index, now)


def promised_times(g: GNode, facts: AbstractSet[Atom], promises: Sequence[PromiseView],
                   now: int, semantics: Semantics = "cx") -> Promised:
    """sat, From and Until of g, given the active promises (ties: earlier in promises wins)."""
    world = _world(atoms(g), facts, promises, now)
    if semantics == "cx":
        return _cx_node(cx_root(g), world)
    if semantics == "paper":
        return _paper_node(g, world)
    raise ValueError(f"unknown semantics {semantics!r}; expected 'cx' or 'paper'")


def cx_root(g: GNode) -> GNode:
    """The CX wraps a top-level atom (equality included) in a conjunction (docs/cx.md §5.1)."""
    return GAnd((g,)) if isinstance(g, (GAtom, GEq)) else g


def _cx_node(g: GNode, w: _World) -> Promised:
    match g:
        case GAtom(atom):
            return _promised(atom in w.facts, w.best(atom, False), w.best(atom, True))
        case GNot(child):
            return _swap(_cx_node(child, w))
        case GAnd(cs):
            return _cx_and([_cx_node(c, w) for c in cs])
        case GOr(cs):
            return _cx_or([_cx_node(c, w) for c in cs])
        case GEq() | GForall() | GExists():
            return Promised(holds(g, w.facts), None, None)
    raise TypeError(f"not a ground formula: {g!r}")


def _cx_and(kids: Sequence[Promised]) -> Promised:
    sat = all(k.sat for k in kids)
    return _promised(sat, _cx_and_from(kids, sat), _cx_and_until(kids, sat))


def _cx_and_from(kids: Sequence[Promised], sat: bool) -> _Time:
    """If unsat and every unsat kid has F: F = max F over them, FG = their FGs concatenated."""
    open_ = [k for k in kids if not k.sat]
    if sat or any(k.from_ is None for k in open_):
        return _NEVER
    return (max(k.from_ for k in open_), tuple(g for k in open_ for g in k.from_goals))


def _cx_and_until(kids: Sequence[Promised], sat: bool) -> _Time:
    """If sat and every kid (at least one) has U: U = min U, UG = that of the first minimal kid."""
    if not sat or not kids or any(k.until is None for k in kids):
        return _NEVER
    return _first_min(_until(k) for k in kids)


def _cx_or(kids: Sequence[Promised]) -> Promised:
    sat = any(k.sat for k in kids)
    return _promised(sat, _cx_or_from(kids, sat), _cx_or_until(kids, sat))


def _cx_or_from(kids: Sequence[Promised], sat: bool) -> _Time:
    """If unsat: F = min F over the kids that have one, FG = that of the first minimal kid."""
    return _NEVER if sat else _first_min(_from(k) for k in kids)


def _cx_or_until(kids: Sequence[Promised], sat: bool) -> _Time:
    """If sat and every sat kid has U: U = max over them; UG = UGs of the *unsat* kids (bug)."""
    held = [k for k in kids if k.sat]
    if not sat or any(k.until is None for k in held):
        return _NEVER
    wrong = tuple(g for k in kids if not k.sat and k.until is not None for g in k.until_goals)
    return (max(k.until for k in held), wrong)


def _paper_node(g: GNode, w: _World) -> Promised:
    match g:
        case GAtom(atom):
            return _paper_literal(atom in w.facts, w.best(atom, False), w.best(atom, True), w.now)
        case GEq(a, b):
            return _paper_literal(a == b, _NEVER, _NEVER, w.now)
        case GNot(child):
            return _swap(_paper_node(child, w))
        case GAnd(cs) | GForall(cs):
            return _paper_and([_paper_node(c, w) for c in cs], w.now)
        case GOr(cs) | GExists(cs):
            return _swap(_paper_and([_swap(_paper_node(c, w)) for c in cs], w.now))
    raise TypeError(f"not a ground formula: {g!r}")


def _paper_literal(sat: bool, promised: _Time, broken: _Time, now: int) -> Promised:
    """From = now if true, else the first minimal promise; Until = now if false, else the
    first minimal promise of the complement; None (∞) without one."""
    return _promised(sat, (now, ()) if sat else promised, broken if sat else (now, ()))


def _paper_and(kids: Sequence[Promised], now: int) -> Promised:
    """From = max From (None if any is None, now if no kids), goals of every kid;
    Until = now without goals if unsat, else min over the Untils that are not None, goals of
    the first minimal kid. A disjunction is its De Morgan dual:
    (or a b) = (not (and (not a) (not b))).

    An unsat conjunction is no longer satisfied now, as an unsat literal is: the min would pick
    a late negated promise of a sat kid (valid_at < now). By the dual, a satisfied formula has
    From = now and names no promiser, as the paper notes for a satisfied precondition."""
    sat = all(k.sat for k in kids)
    if not kids:
        return _promised(sat, (now, ()), _NEVER)
    if any(k.from_ is None for k in kids):
        from_: _Time = _NEVER
    else:
        from_ = (max(k.from_ for k in kids), tuple(g for k in kids for g in k.from_goals))
    until = _first_min(_until(k) for k in kids) if sat else (now, ())
    return _promised(sat, from_, until)


def formulable(p: Promised, now: int, lookahead: int, semantics: Semantics = "cx",
               promises_enabled: bool = True) -> bool:
    """The lookahead test (docs/cx.md §6). cx: sat ∨ (F ≠ −1 ∧ now ≤ F ∧ F − now < lt);
    paper: sat ∨ From ≤ now + lt. Without promises both are sat."""
    if semantics not in SEMANTICS:
        raise ValueError(f"unknown semantics {semantics!r}; expected 'cx' or 'paper'")
    if p.sat or not promises_enabled or p.from_ is None:
        return p.sat
    if semantics == "cx":
        return now <= p.from_ and p.from_ - now < lookahead
    return p.from_ <= now + lookahead


# --- history (docs/cx.md §5.4) --------------------------------------------------------------

_Path = tuple[int, ...]


class CxTracker:
    """The CX's stored node values for one ground formula, updated as in docs/cx.md §5.4.

    Each update is one batch: the new facts and promises are in place, then every node is
    settled bottom-up, clear rules before set rules. A set rule fires only when it changes the
    stored time, so goal lists go stale when the time stays; atoms and negations mirror
    their child, with its goal lists. Parents do not see the transient −1 of a child whose
    value is replaced within one update. A fresh tracker's first update is promised_times cx.
    """

    def __init__(self, g: GNode) -> None:
        self._root = cx_root(g)
        self._atoms = atoms(g)
        self._nodes: dict[_Path, Promised] = {}
        self._picks: dict[tuple[_Path, bool], _Time] = {}

    def update(self, facts: AbstractSet[Atom], promises: Sequence[PromiseView],
               now: int) -> Promised:
        """Settle every node for the new facts and active promises; the root's values."""
        world = _world(self._atoms, facts, promises, now)
        return self._settle(self._root, (), world)

    def _settle(self, g: GNode, path: _Path, w: _World) -> Promised:
        match g:
            case GAtom(atom):
                return _promised(atom in w.facts, self._pick(atom, False, path, w),
                                 self._pick(atom, True, path, w))
            case GNot(child):
                return _swap(self._settle(child, path + (0,), w))
            case GAnd(cs) | GOr(cs):
                kids = [self._settle(c, path + (i,), w) for i, c in enumerate(cs)]
                rule = _track_and if isinstance(g, GAnd) else _track_or
                stored = self._nodes.get(path, Promised(False, None, None))
                self._nodes[path] = rule(stored, kids)
                return self._nodes[path]
        return _cx_node(g, w)

    def _pick(self, atom: Atom, negated: bool, path: _Path, w: _World) -> _Time:
        """Predicate level (docs/cx.md §5.2): keep the stored time while a promise with exactly that time
        remains, else fall back; take the first minimal promise if it is earlier."""
        stored = self._picks.get((path, negated), _NEVER)
        offered = w.promises.get((atom, negated), ())
        if all(t != stored[0] for t, _ in offered):
            stored = _NEVER
        best = _first_min(offered)
        if best[0] is not None and (stored[0] is None or best[0] < stored[0]):
            stored = best
        self._picks[(path, negated)] = stored
        return stored


def _track(stored: _Time, cleared: bool, candidate: _Time) -> _Time:
    """Clear to −1 if the clear rule holds, then set to the candidate if that changes the time."""
    current = _NEVER if cleared else stored
    return candidate if candidate[0] is not None and candidate[0] != current[0] else current


def _carried(kids: Sequence[Promised], time: int | None, until: bool) -> bool:
    return any((k.until if until else k.from_) == time for k in kids)


def _track_and(stored: Promised, kids: Sequence[Promised]) -> Promised:
    """F clears if an unsat kid has no F or no kid carries F; U clears if no sat kid has a U
    or no kid carries U."""
    sat = all(k.sat for k in kids)
    from_cleared = any(k.from_ is None for k in kids if not k.sat) \
        or not _carried(kids, stored.from_, until=False)
    until_cleared = all(k.until is None for k in kids if k.sat) \
        or not _carried(kids, stored.until, until=True)
    return _promised(sat, _track(_from(stored), from_cleared, _cx_and_from(kids, sat)),
                     _track(_until(stored), until_cleared, _cx_and_until(kids, sat)))


def _track_or(stored: Promised, kids: Sequence[Promised]) -> Promised:
    """F clears if sat or no kid carries F; U clears if unsat, a sat kid has no U, or no kid
    carries U."""
    sat = any(k.sat for k in kids)
    from_cleared = sat or not _carried(kids, stored.from_, until=False)
    until_cleared = not sat or any(k.until is None for k in kids if k.sat) \
        or not _carried(kids, stored.until, until=True)
    return _promised(sat, _track(_from(stored), from_cleared, _cx_or_from(kids, sat)),
                     _track(_until(stored), until_cleared, _cx_or_until(kids, sat)))
