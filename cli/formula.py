"""The ``promisecheck formula`` command: From/Until and the lookahead test of one formula.

Request (JSON object)::

    {"semantics": "cx" | "paper",            default "cx"
     "objects": {type: [name, ...]},          default {}
     "facts": [[pred, arg, ...], ...],        default []
     "promises": [{"atom": [pred, arg, ...], "negated": bool (default false),
                   "valid_at": int >= 0, "goal": "goal@agent"}, ...],   default []
     "now": int >= 0,                         required
     "lookahead": int >= 0,                   default 0
     "formula": "(and ...)"}                  required, ground after the quantifiers

Reply: ``{"satisfied", "from", "until", "from_goals", "until_goals", "formulable"}`` with
null for the code's −1 (the paper's ∞). The promises are the active ones, in tie-breaking
order.
"""
from __future__ import annotations

import json
import re
import sys
from dataclasses import dataclass
from typing import Any, BinaryIO, Mapping, NoReturn, Sequence, TextIO

from promisecheck.model.errors import InputError
from promisecheck.model.formula import (
    SEMANTICS,
    Atom,
    GNode,
    Pos,
    PromiseView,
    Semantics,
    formulable,
    ground,
    make_atom,
    parse_formula,
    promised_times,
)

Path = tuple[str | int, ...]
_KEYS = ("semantics", "objects", "facts", "promises", "now", "lookahead", "formula")
_PROMISE_KEYS = ("atom", "negated", "valid_at", "goal")
_NAME = re.compile(r"[A-Za-z][A-Za-z0-9_\-]*")
_BLANK = re.compile(r"[ \t\n\r]*")
_GOAL_AT_AGENT = re.compile(r"[^@\s]+@[A-Za-z][A-Za-z0-9_\-]*")


# --- JSON with positions --------------------------------------------------------------------

@dataclass(frozen=True)
class SourceMap:
    """Where the parts of a JSON text lie: value spans and key offsets, by path."""
    text: str
    spans: Mapping[Path, tuple[int, int]]
    keys: Mapping[Path, int]

    def position(self, path: Path) -> Pos | None:
        """(line, column) of the value at path, or of its nearest ancestor in the map."""
        for cut in range(len(path), -1, -1):
            if path[:cut] in self.spans:
                return _line_column(self.text, self.spans[path[:cut]][0])
        return None

    def key_position(self, path: Path) -> Pos | None:
        """(line, column) of the key naming path, else of the value."""
        if path in self.keys:
            return _line_column(self.text, self.keys[path])
        return self.position(path)

    def verbatim(self, path: Path) -> bool:
        """The value at path is a JSON string written without escapes."""
        span = self.spans.get(path)
        return span is not None and "\\" not in self.text[span[0]:span[1]]


def _line_column(text: str, offset: int) -> Pos:
    return (text.count("\n", 0, offset) + 1, offset - (text.rfind("\n", 0, offset) + 1) + 1)


class _JsonReader:
    """A JSON reader that records where every key and value is; duplicate keys are errors."""

    def __init__(self, text: str, source: str) -> None:
        self.text = text
        self.source = source
        self.spans: dict[Path, tuple[int, int]] = {}
        self.keys: dict[Path, int] = {}
        self.scalars = json.JSONDecoder()

    def fail(self, offset: int, message: str) -> NoReturn:
        line, column = _line_column(self.text, offset)
        raise InputError(message, source=self.source, line=line, column=column)

    def skip(self, i: int) -> int:
        return _BLANK.match(self.text, i).end()

    def expect(self, i: int, char: str, message: str) -> int:
        if not self.text.startswith(char, i):
            raise json.JSONDecodeError(message, self.text, i)
        return i + 1

    def value(self, i: int, path: Path) -> tuple[Any, int]:
        i = self.skip(i)
        if self.text.startswith("{", i):
            value, end = self.object(i, path)
        elif self.text.startswith("[", i):
            value, end = self.array(i, path)
        else:
            value, end = self.scalar(i)
        self.spans[path] = (i, end)
        return value, end

    def scalar(self, i: int) -> tuple[Any, int]:
        """A string, number, true, false or null; a number too long for Python's int
        conversion (4300 digits) is an error at its position, not a ValueError."""
        try:
            return self.scalars.raw_decode(self.text, i)
        except json.JSONDecodeError:
            raise
        except ValueError:
            self.fail(i, f"invalid JSON: number with more than {sys.get_int_max_str_digits()} "
                         "digits")

    def object(self, i: int, path: Path) -> tuple[dict[str, Any], int]:
        found: dict[str, Any] = {}
        i = self.skip(i + 1)
        done = self.text.startswith("}", i)
        while not done:
            self.expect(i, '"', "Expecting property name enclosed in double quotes")
            key, after = self.scalars.raw_decode(self.text, i)
            if key in found:
                self.fail(i, f"invalid JSON: duplicate key {key!r}")
            self.keys[path + (key,)] = i
            i = self.expect(self.skip(after), ":", "Expecting ':' delimiter")
            found[key], i = self.value(i, path + (key,))
            i, done = self.next_item(i, "}")
        return found, i + 1

    def array(self, i: int, path: Path) -> tuple[list[Any], int]:
        items: list[Any] = []
        i = self.skip(i + 1)
        done = self.text.startswith("]", i)
        while not done:
            item, i = self.value(i, path + (len(items),))
            items.append(item)
            i, done = self.next_item(i, "]")
        return items, i + 1

    def next_item(self, i: int, close: str) -> tuple[int, bool]:
        """After an item: (start of the next one, False) after ',', (the bracket, True)."""
        i = self.skip(i)
        if self.text.startswith(close, i):
            return i, True
        return self.skip(self.expect(i, ",", "Expecting ',' delimiter")), False


def load_json(text: str, *, source: str = "<stdin>") -> tuple[Any, SourceMap]:
    """The JSON value of text and where its parts are; syntax errors are InputErrors."""
    reader = _JsonReader(text, source)
    try:
        value, end = reader.value(0, ())
    except json.JSONDecodeError as e:
        raise InputError(f"invalid JSON: {e.msg}", source=source, line=e.lineno,
                         column=e.colno) from None
    except RecursionError:
        raise InputError("invalid JSON: nested too deeply", source=source, line=1) from None
    end = reader.skip(end)
    if end != len(text):
        reader.fail(end, "invalid JSON: expected end of input after the request")
    return value, SourceMap(text, reader.spans, reader.keys)


# --- the request ----------------------------------------------------------------------------

def _dotted(path: Path) -> str:
    text = "".join(f"[{p}]" if isinstance(p, int) else f".{p}" for p in path)
    return text[1:] if text.startswith(".") else text or "request"


def _kind(value: Any) -> str:
    """The JSON name of a value's type, for messages."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "a boolean"
    return {int: "an integer", float: "a number", str: "a string", list: "a list",
            dict: "an object"}.get(type(value), type(value).__name__)


@dataclass(frozen=True)
class _Fields:
    """Reads the request's fields; every error names the field, where it is and what is
    expected."""
    source: str
    where: SourceMap | None

    def fail(self, path: Path, message: str, *, at_key: bool = False) -> NoReturn:
        at = None if self.where is None else \
            self.where.key_position(path) if at_key else self.where.position(path)
        raise InputError(f"{_dotted(path)}: {message}", source=self.source,
                         line=at[0] if at else None, column=at[1] if at else None)

    def expect(self, ok: bool, path: Path, expected: str, value: Any) -> None:
        if not ok:
            shown = f" {value!r}" if isinstance(value, (int, float, str)) else ""
            self.fail(path, f"expected {expected}, got {_kind(value)}{shown}")

    def mapping(self, value: Any, path: Path, keys: Sequence[str],
                required: Sequence[str]) -> Mapping[str, Any]:
        self.expect(isinstance(value, dict), path, "an object", value)
        for key in value:
            if key not in keys:
                self.fail(path + (key,), f"unknown key {key!r}; expected one of: "
                                         + ", ".join(keys), at_key=True)
        for key in required:
            if key not in value:
                self.fail(path, f"missing key {key!r}")
        return value

    def natural(self, value: Any, path: Path) -> int:
        ok = isinstance(value, int) and not isinstance(value, bool) and value >= 0
        self.expect(ok, path, "a non-negative integer", value)
        return value

    def name(self, value: Any, path: Path) -> str:
        ok = isinstance(value, str) and _NAME.fullmatch(value) is not None
        self.expect(ok, path, "a name (a letter, then letters, digits, '-' or '_')", value)
        return value

    def names(self, value: Any, path: Path) -> list[str]:
        self.expect(isinstance(value, list), path, "a list of names", value)
        return [self.name(v, path + (i,)) for i, v in enumerate(value)]

    def atom(self, value: Any, path: Path) -> Atom:
        ok = isinstance(value, list) and len(value) > 0
        self.expect(ok, path, "a non-empty list [predicate, argument, ...]", value)
        names = self.names(value, path)
        return make_atom(names[0], names[1:])


def _semantics(fields: _Fields, value: Any) -> Semantics:
    fields.expect(value in SEMANTICS, ("semantics",), "'cx' or 'paper'", value)
    return value


def _objects(fields: _Fields, value: Any) -> dict[str, list[str]]:
    fields.expect(isinstance(value, dict), ("objects",), "an object {type: [name, ...]}", value)
    for kind in value:
        fields.name(kind, ("objects", kind))
    return {kind: fields.names(names, ("objects", kind)) for kind, names in value.items()}


def _facts(fields: _Fields, value: Any) -> frozenset[Atom]:
    fields.expect(isinstance(value, list), ("facts",), "a list of [predicate, argument, ...]",
                  value)
    return frozenset(fields.atom(fact, ("facts", i)) for i, fact in enumerate(value))


def _promise(fields: _Fields, value: Any, path: Path) -> PromiseView:
    entry = fields.mapping(value, path, _PROMISE_KEYS, ("atom", "valid_at", "goal"))
    negated = entry.get("negated", False)
    fields.expect(isinstance(negated, bool), path + ("negated",), "true or false", negated)
    atom = fields.atom(entry["atom"], path + ("atom",))
    valid_at = fields.natural(entry["valid_at"], path + ("valid_at",))
    goal = entry["goal"]
    fields.expect(isinstance(goal, str) and _GOAL_AT_AGENT.fullmatch(goal) is not None,
                  path + ("goal",), "a string 'goal@agent' (the goal's name, '@', an agent name)",
                  goal)
    return PromiseView(atom, negated, valid_at, goal)


def _promises(fields: _Fields, value: Any) -> tuple[PromiseView, ...]:
    fields.expect(isinstance(value, list), ("promises",), "a list of promise objects", value)
    return tuple(_promise(fields, p, ("promises", i)) for i, p in enumerate(value))


def _formula(fields: _Fields, value: Any, objects: dict[str, list[str]]) -> GNode:
    """Parse and ground the formula. Error positions are in the JSON text when the string
    has no escapes, else in the formula text."""
    path = ("formula",)
    fields.expect(isinstance(value, str), path, "a PDDL formula as a string", value)
    if fields.where is not None and fields.where.verbatim(path):
        line, column = fields.where.position(path)
        source, column = fields.source, column + 1
    else:
        source, line, column = f"{fields.source} (formula)", 1, 1
    formula = parse_formula(value, source=source, line=line, column=column)
    return ground(formula, objects, source=source)


def answer(request: Mapping[str, Any], *, source: str = "<stdin>",
           source_map: SourceMap | None = None) -> dict[str, Any]:
    """The reply to one request (see the module docstring); InputError for a bad request."""
    fields = _Fields(source, source_map)
    req = fields.mapping(request, (), _KEYS, ("now", "formula"))
    semantics = _semantics(fields, req.get("semantics", "cx"))
    objects = _objects(fields, req.get("objects", {}))
    facts = _facts(fields, req.get("facts", []))
    promises = _promises(fields, req.get("promises", []))
    now = fields.natural(req["now"], ("now",))
    lookahead = fields.natural(req.get("lookahead", 0), ("lookahead",))
    g = _formula(fields, req["formula"], objects)
    p = promised_times(g, facts, promises, now, semantics)
    return {"satisfied": p.sat, "from": p.from_, "until": p.until,
            "from_goals": list(p.from_goals), "until_goals": list(p.until_goals),
            "formulable": formulable(p, now, lookahead, semantics)}


def answer_text(text: str, source: str = "<stdin>") -> str:
    """The reply to a JSON request, as JSON; bad JSON and bad fields are InputErrors."""
    request, where = load_json(text, source=source)
    return json.dumps(answer(request, source=source, source_map=where))


def read_request(file: str | None, stdin: BinaryIO | TextIO) -> tuple[str, str]:
    """(text, source) of a request: FILE, or standard input for None or "-".  UTF-8, with or
    without a byte-order mark; undecodable bytes and unreadable files are InputErrors."""
    if file is None or file == "-":
        source = "<stdin>"
        data = stdin.buffer.read() if hasattr(stdin, "buffer") else stdin.read()
    elif file == "":
        raise InputError("expected a request file name, got an empty one", source="command line")
    else:
        source = file
        try:
            with open(file, "rb") as handle:
                data = handle.read()
        except OSError as exc:
            raise InputError(f"cannot read the request: {exc.strerror or exc}", source=file) \
                from None
    if isinstance(data, str):
        return data.removeprefix("\ufeff"), source
    try:
        return data.decode("utf-8-sig"), source
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        raise InputError(f"not UTF-8 text: byte {exc.object[exc.start]:#04x} at offset "
                         f"{exc.start}; expected a JSON request in UTF-8", source=source,
                         line=line) from None


def main(argv: Sequence[str] | None = None) -> int:
    """``promisecheck formula [FILE]``, the same as the ``formula`` command of the toolkit
    (exit 0, or 3 with a one-line message for bad input)."""
    from promisecheck.cli.main import main as toolkit_main
    return toolkit_main(["formula", *(sys.argv[1:] if argv is None else argv)])
