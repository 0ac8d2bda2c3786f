"""Parameters and the few macros of scenario files, expanded before anything is checked.

`$name` is a parameter's value, `{name}` inside a name interpolates it, `@name` splices a
list (a list parameter or a `(let name ...)`); `(take N x...)`, `(numbered P FROM TO)`,
`(by PARAM (VALUE form...)...)`, `(for ((?v x...) ...) form...)` and `(if COND form...)`
splice forms.  Expanded nodes keep the position of the text they came from.
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field, replace

from promisecheck.scenarios.sexpr import Sx

Value = str | tuple[str, ...]
_INTERP = re.compile(r"\{([A-Za-z][A-Za-z0-9_-]*)\}")
INT = re.compile(r"-?[0-9]+\Z")


@dataclass
class Env:
    values: dict[str, Value] = field(default_factory=dict)


def atom(text: str, at: Sx) -> Sx:
    return Sx(text, None, at.source, at.line, at.column)


def expand(node: Sx, env: Env) -> list[Sx]:
    """The node with every macro expanded; a list of nodes because macros splice."""
    if not node.is_list:
        return _expand_atom(node, env)
    head = node.head
    if head in _MACROS:
        return _MACROS[head](node, env)
    items: list[Sx] = []
    for it in node.items:
        items += expand(it, env)
    return [replace(node, items=tuple(items))]


def expand_one(node: Sx, env: Env) -> Sx:
    out = expand(node, env)
    if len(out) != 1:
        raise node.error(f"expected this to expand to one value, got {len(out)}")
    return out[0]


def _expand_atom(node: Sx, env: Env) -> list[Sx]:
    t = node.text
    if node.quoted:
        return [node]
    if t.startswith("@") and len(t) > 1:
        v = _lookup(node, t[1:], env)
        return [atom(x, node) for x in (v if isinstance(v, tuple) else (v,))]
    if t.startswith("$") and len(t) > 1:
        v = _lookup(node, t[1:], env)
        if isinstance(v, tuple):
            raise node.error(f"'{t[1:]}' is a list: write @{t[1:]} to splice it")
        return [atom(v, node)]
    if "{" in t:
        def sub(m: re.Match) -> str:
            v = _lookup(node, m.group(1), env)
            return " ".join(v) if isinstance(v, tuple) else v
        return [atom(_INTERP.sub(sub, t), node)]
    return [node]


def _lookup(node: Sx, name: str, env: Env) -> Value:
    if name not in env.values:
        known = ", ".join(sorted(env.values)) or "none"
        raise node.error(f"unknown parameter or list '{name}'; declared: {known}")
    return env.values[name]


def _args(node: Sx, env: Env, start: int = 1) -> list[Sx]:
    out: list[Sx] = []
    for it in node.items[start:]:
        out += expand(it, env)
    return out


def whole(node: Sx, what: str) -> int:
    """An integer atom, or an InputError naming what was expected."""
    if node.is_list or not INT.match(node.text):
        shown = "a list" if node.is_list else f"'{node.text}'"
        raise node.error(f"expected {what} (a whole number), got {shown}")
    return int(node.text)


def _take(node: Sx, env: Env) -> list[Sx]:
    args = _args(node, env)
    if not args:
        raise node.error("expected (take N item...)")
    n = whole(args[0], "a count")
    if not 0 <= n <= len(args) - 1:
        raise args[0].error(f"expected a count from 0 to {len(args) - 1}, got {n}")
    return args[1:1 + n]


def _numbered(node: Sx, env: Env) -> list[Sx]:
    args = _args(node, env)
    if len(args) != 3 or args[0].is_list:
        raise node.error("expected (numbered PREFIX FROM TO)")
    lo, hi = whole(args[1], "FROM"), whole(args[2], "TO")
    return [atom(f"{args[0].text}{i}", node) for i in range(lo, hi + 1)]


def _by(node: Sx, env: Env) -> list[Sx]:
    if len(node.items) < 2 or node.items[1].is_list:
        raise node.error("expected (by PARAMETER (VALUE form...) ...)")
    v = _lookup(node.items[1], node.items[1].text, env)
    for branch in node.items[2:]:
        if not branch.is_list or not branch.items or branch.items[0].is_list:
            raise branch.error("expected (VALUE form...)")
        if branch.items[0].text == v:
            return _args(branch, env)
    raise node.error(f"no branch for {node.items[1].text} = {v}")


def _for(node: Sx, env: Env) -> list[Sx]:
    if len(node.items) < 2 or not node.items[1].is_list:
        raise node.error("expected (for ((?v item...) ...) form...)")
    columns = []
    for b in node.items[1].items:
        if not b.is_list or not b.items or b.items[0].is_list \
                or not b.items[0].text.startswith("?"):
            raise b.error("expected (?variable item...)")
        columns.append((b.items[0].text, [x.text for x in _args(b, env)]))
    out: list[Sx] = []
    for row in zip(*(vals for _, vals in columns)):
        sub = {v: x for (v, _), x in zip(columns, row)}
        for form in node.items[2:]:
            out += expand(_substitute(form, sub), env)
    return out


def _substitute(node: Sx, sub: dict[str, str]) -> Sx:
    if not node.is_list:
        if node.text in sub:
            return atom(sub[node.text], node)
        if "?" in node.text and not node.text.startswith("?") and not node.quoted:
            text = node.text     # DELIVER-?m: a name built from a loop variable
            for v in sorted(sub, key=len, reverse=True):
                text = text.replace(v, sub[v])
            return atom(text, node)
        return node
    return replace(node, items=tuple(_substitute(i, sub) for i in node.items))


def _if(node: Sx, env: Env) -> list[Sx]:
    if len(node.items) < 2:
        raise node.error("expected (if CONDITION form...)")
    return _args(node, env, 2) if _test(node.items[1], env) else []


def _test(c: Sx, env: Env) -> bool:
    if not c.is_list:
        v = expand_one(c, env)
        if v.text in ("yes", "no"):
            return v.text == "yes"
        raise c.error(f"expected yes, no or (= A B), (member X item...), (not C), got '{v.text}'")
    h = c.head
    if h == "not" and len(c.items) == 2:
        return not _test(c.items[1], env)
    args = [x.text for x in _args(c, env)]
    if h == "=" and len(args) == 2:
        return args[0] == args[1]
    if h == "member" and args:
        return args[0] in args[1:]
    raise c.error("expected yes, no, (= A B), (member X item...) or (not C)")


def _let_is_top_level(node: Sx, env: Env) -> list[Sx]:
    raise node.error("(let NAME item...) belongs at the top of the scenario")


_MACROS = {"take": _take, "numbered": _numbered, "by": _by, "for": _for, "if": _if,
           "let": _let_is_top_level}
