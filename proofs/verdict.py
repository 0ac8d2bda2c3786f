"""The typed results every engine returns: a status, a Verdict per property, a Counterexample.

A check ends as one of four statuses: proved, no counterexample up to
depth k, violated (with a trace replayed on the executive), or unknown (with the reason).
`Status` is a `StrEnum` whose values are the words printed in reports, so a status compares
equal to its text.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any


class Status(StrEnum):
    PROVED = "proved"
    HOLDS_TO_DEPTH = "no counterexample up to depth"
    VIOLATED = "violated"
    UNKNOWN = "unknown"


HOLDS_TO_DEPTH = Status.HOLDS_TO_DEPTH
VIOLATED = Status.VIOLATED
UNKNOWN = Status.UNKNOWN
PROVED = Status.PROVED

INTERRUPTED = "interrupted"
"""The reason of every verdict left open when the user interrupts a run (Ctrl-C)."""
def interrupt_in_ctypes(exc: BaseException) -> bool:
    """A Ctrl-C that arrived while ctypes was converting the arguments of a z3 call: ctypes
    wraps the KeyboardInterrupt in an ArgumentError ("argument 2: <class 'KeyboardInterrupt'>")."""
    import ctypes
    return isinstance(exc, ctypes.ArgumentError) and "KeyboardInterrupt" in str(exc)


INTERRUPT_REASONS = ("interrupted from keyboard", "interrupted", "canceled")
"""z3's reason_unknown() after a query was cancelled: by Ctrl-C, unless the caller's own time
limit ran out (then the reason is "timeout", or "canceled" at the deadline)."""


@dataclass
class Counterexample:
    """A violation of `property`: states 0..n and the n steps between them, as the executive
    replayed them, and the claim's concrete message on the last state or step."""
    property: str
    steps: list[Any]
    states: list[Any]
    message: str
    loop: int | None = None
    """A lasso: the last state returns (in abstract time) to states[loop] (ITF's `loop`)."""


@dataclass
class Verdict:
    """One property's result.  `depth` is the depth fully checked (or where it was violated)."""
    property: str
    status: Status
    depth: int
    reason: str = ""
    trace: Counterexample | None = None
    seconds: float = 0.0
    certificate: Any = None
    """A proved verdict's certificate (proofs/certificate.py), re-checked by two solvers."""

    def describe(self) -> str:
        if self.status == HOLDS_TO_DEPTH:
            return f"{HOLDS_TO_DEPTH} {self.depth}" + (f" ({self.reason})" if self.reason else "")
        if self.status == VIOLATED:
            return f"violated at depth {self.depth}: {self.reason}"
        if self.status == UNKNOWN and self.depth < 0:
            return f"unknown, no depth checked: {self.reason}"
        if self.status == UNKNOWN:
            return f"unknown after depth {self.depth}: {self.reason}"
        return f"proved ({self.reason})"


@dataclass
class Progress:
    """BMC's progress report after each depth: seconds since start and the properties open;
    while the encoding is being built, `building` says what (and `depth` is the depth being
    prepared)."""
    depth: int
    seconds: float
    open: list[str] = field(default_factory=list)
    building: str = ""


__all__ = ["Status", "Verdict", "Counterexample", "Progress", "HOLDS_TO_DEPTH", "VIOLATED",
           "UNKNOWN", "PROVED", "INTERRUPTED", "INTERRUPT_REASONS"]
