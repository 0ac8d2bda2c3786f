"""S-expressions with positions: the syntax of scenario files and of PDDL.

Every node remembers its file, line and column (1-based), so an error found long after
reading — an unknown predicate, a wrong arity — still names the exact token.  Comments run
from `;` to the end of the line; `"..."` is a string atom (no escapes but `\\"`).
"""
from __future__ import annotations

from dataclasses import dataclass, field

from promisecheck.model.errors import InputError


@dataclass(frozen=True, eq=False)
class Sx:
    """An atom (`items is None`, `text` set) or a list (`items` set) at file:line:col."""
    text: str
    items: tuple["Sx", ...] | None
    source: str
    line: int
    column: int
    quoted: bool = False
    origin: tuple[str, ...] = field(default=())

    @property
    def is_list(self) -> bool:
        return self.items is not None

    @property
    def head(self) -> str | None:
        """The first atom of a list, e.g. `goal-class` for `(goal-class X ...)`."""
        if self.items and not self.items[0].is_list:
            return self.items[0].text
        return None

    def error(self, message: str) -> InputError:
        """An InputError at this node: `FILE:LINE:COL: message`."""
        return InputError(message, source=self.source, line=self.line, column=self.column)

    def __str__(self) -> str:
        return to_text(self)


def to_text(node: Sx) -> str:
    """The node as one line of text, single-spaced: `(and (p ?x) (q))`."""
    if node.items is None:
        return f'"{node.text}"' if node.quoted else node.text
    return "(" + " ".join(to_text(i) for i in node.items) + ")"


def read_text(text: str, source: str) -> list[Sx]:
    """Every top-level s-expression of `text`; InputError at the offending character."""
    return _Reader(text, source).read_all()


def read_file(path: str, shown: str | None = None) -> list[Sx]:
    """Read a file as UTF-8 s-expressions; errors name `shown` (default: the path)."""
    shown = shown or path
    try:
        with open(path, "rb") as fh:
            raw = fh.read()
    except OSError as exc:
        raise InputError(f"cannot read: {exc.strerror}", source=shown) from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw.count(b"\n", 0, exc.start) + 1
        col = exc.start - (raw.rfind(b"\n", 0, exc.start) + 1) + 1
        raise InputError(f"expected UTF-8 text, got byte 0x{raw[exc.start]:02x}",
                         source=shown, line=line, column=col) from None
    return read_text(text, shown)


_DELIMS = set("();\"") | set(" \t\r\n\f\v")


class _Reader:
    def __init__(self, text: str, source: str) -> None:
        self.text, self.source = text, source
        self.i, self.line, self.col = 0, 1, 1

    def _err(self, message: str, line: int | None = None, col: int | None = None) -> InputError:
        return InputError(message, source=self.source, line=line or self.line,
                          column=col or self.col)

    def _advance(self) -> str:
        ch = self.text[self.i]
        self.i += 1
        if ch == "\n":
            self.line, self.col = self.line + 1, 1
        else:
            self.col += 1
        return ch

    def _skip(self) -> None:
        while self.i < len(self.text):
            ch = self.text[self.i]
            if ch == ";":
                while self.i < len(self.text) and self.text[self.i] != "\n":
                    self._advance()
            elif ch.isspace():
                self._advance()
            else:
                return

    def read_all(self) -> list[Sx]:
        out = []
        while True:
            self._skip()
            if self.i >= len(self.text):
                return out
            out.append(self._node())

    def _node(self) -> Sx:
        line, col = self.line, self.col
        ch = self.text[self.i]
        if ch == ")":
            raise self._err("unbalanced ')': no '(' is open here")
        if ch == "(":
            return self._list(line, col)
        if ch == '"':
            return self._string(line, col)
        start = self.i
        while self.i < len(self.text) and self.text[self.i] not in _DELIMS:
            ch = self.text[self.i]
            if not ch.isprintable():
                raise self._err(f"unexpected control character {ch!r}")
            self._advance()
        return Sx(self.text[start:self.i], None, self.source, line, col)

    def _list(self, line: int, col: int) -> Sx:
        self._advance()
        items = []
        while True:
            self._skip()
            if self.i >= len(self.text):
                raise self._err(f"unbalanced '(': the list opened at {line}:{col} is never "
                                "closed", line, col)
            if self.text[self.i] == ")":
                self._advance()
                return Sx("", tuple(items), self.source, line, col)
            items.append(self._node())

    def _string(self, line: int, col: int) -> Sx:
        self._advance()
        chars = []
        while self.i < len(self.text):
            ch = self._advance()
            if ch == "\\" and self.i < len(self.text) and self.text[self.i] == '"':
                chars.append(self._advance())
            elif ch == '"':
                return Sx("".join(chars), None, self.source, line, col, quoted=True)
            elif ch == "\n":
                break
            else:
                chars.append(ch)
        raise self._err("unterminated string: expected '\"' before the end of the line",
                        line, col)
