"""The toolkit's one root exception and the user-facing errors derived from it."""
from __future__ import annotations


class PromisecheckError(Exception):
    """Root of every error the toolkit raises on purpose."""


class InputError(PromisecheckError):
    """Bad user input: names the source (file), the line and what was expected."""

    def __init__(self, message: str, *, source: str = "<input>", line: int | None = None,
                 column: int | None = None) -> None:
        self.source = source
        self.line = line
        self.column = column
        self.bare_message = message
        where = source if line is None else f"{source}:{line}" + (f":{column}" if column else "")
        super().__init__(f"{where}: {message}")


class IllegalStep(PromisecheckError):
    """A step was applied in a state where its guard is false."""


class LifecycleError(PromisecheckError):
    """A goal mode transition that the CX does not allow."""
