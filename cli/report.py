"""What `check` and `finding` show for a violation, written once: the trace as a program, the
wait-for edges, the ITF file and the timeline; and the output paths, checked before a run.

An output path is checked before the (possibly long) run so that a typo does not throw the run
away: its folder must exist (no folder is created), it must not be a folder itself, and it
must be writable, which is found out by creating the file and removing it again.
"""
from __future__ import annotations

import json
import os
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

from promisecheck.model.errors import InputError
from promisecheck.model.scenario import Scenario
from promisecheck.model.state import State, Step


@dataclass(frozen=True)
class Outputs:
    """The files a counterexample is written to (None: not asked for)."""
    trace: Path | None = None
    timeline: Path | None = None

    def not_written(self) -> list[str]:
        """One line per requested file, for a run without a counterexample."""
        return [f"no counterexample: nothing written to {path} ({option})"
                for option, path in (("--trace", self.trace), ("--timeline", self.timeline))
                if path is not None]


def checked_outputs(trace: str | None, timeline: str | None) -> Outputs:
    """The --trace and --timeline paths, each checked as `output_file` checks."""
    return Outputs(None if trace is None else output_file(trace, "--trace", itf=True),
                   None if timeline is None else output_file(timeline, "--timeline", ".png"))


def output_file(path: str, option: str, suffix: str | None = None, itf: bool = False) -> Path:
    """path, if a file can be written there now; else InputError naming the path and option.
    With `itf`, an existing file must be a promisecheck trace (nothing else is replaced)."""
    out = Path(path)
    if not path:
        raise InputError(f"{option}: expected a file name, got an empty one", source="command line")
    if suffix is not None and out.suffix.lower() != suffix:
        raise InputError(f"{option}: the file name must end in {suffix}, got '{out.name}'",
                         source=path)
    try:
        _writable_file(out, option, itf)
    except (OSError, ValueError) as exc:
        raise InputError(f"{option}: cannot write here: {_reason(exc)}", source=path) from None
    return out


def _writable_file(out: Path, option: str, itf: bool) -> None:
    """Raise InputError/OSError unless out can be (over)written without creating a folder."""
    where = str(out)
    if out.is_dir():
        raise InputError(f"{option}: is a folder; expected a file name", source=where)
    if not out.parent.is_dir():
        raise InputError(f"{option}: the folder '{out.parent}' does not exist or is not a "
                         "folder (no folder is created)", source=where)
    if out.exists():
        if not out.is_file():
            raise InputError(f"{option}: exists and is not a regular file", source=where)
        if itf and not is_promisecheck_trace(out):
            raise InputError(f"{option}: exists and is not a promisecheck trace; refusing to "
                             "overwrite it", source=where)
        with open(out, "r+b"):
            pass
        return
    with open(out, "xb"):
        pass
    out.unlink()


def is_promisecheck_trace(path: Path) -> bool:
    """The file is an ITF trace this toolkit wrote (so replacing it loses nothing)."""
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return False
    return isinstance(doc, dict) and isinstance(doc.get("#meta"), dict) \
        and doc["#meta"].get("source") == "promisecheck"


def output_folder(path: str, option: str, names: Sequence[str], overwrite: bool) -> Path:
    """A folder to write `names` into: it exists, or its parent does (then the folder itself
    is created when written, nothing above it); existing files only with `overwrite`."""
    folder = Path(path)
    try:
        if folder.exists() and not folder.is_dir():
            raise InputError(f"{option}: is not a folder", source=path)
        probe = folder if folder.is_dir() else folder.parent
        if not probe.is_dir():
            raise InputError(f"{option}: neither it nor its parent '{probe}' is a folder "
                             "(only the last folder of the path is created)", source=path)
        with tempfile.TemporaryFile(dir=probe):
            pass
        for name in names:
            if (folder / name).exists() and not overwrite:
                raise InputError("exists; not overwriting it (use --force to replace it)",
                                 source=str(folder / name))
    except (OSError, ValueError) as exc:
        raise InputError(f"{option}: cannot write here: {_reason(exc)}", source=path) from None
    return folder


def _reason(exc: BaseException) -> str:
    return (exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)) or \
        type(exc).__name__


def write_trace(path: Path, doc: dict) -> Path:
    """Write an ITF document (refusing to replace a file that is not a promisecheck trace)."""
    from promisecheck.proofs.trace import write_itf
    try:
        return write_itf(path, doc)
    except OSError as exc:
        raise InputError(f"cannot write the trace: {_reason(exc)}", source=str(path)) from None


@dataclass(frozen=True)
class Shown:
    """A replayed violation to show: the path, its scenario and the violation's text."""
    scenario: Scenario
    states: Sequence[State]
    steps: Sequence[Step]
    property: str
    message: str
    loop: int | None = None


def report_violation(shown: Shown, outputs: Outputs, scenario_args: dict, *,
                     tail: int = 0, wait_for: bool = False) -> None:
    """Print the trace (its last `tail` steps), the wait-for edges of the last state (with
    `wait_for`), then write the ITF trace and draw the timeline that `outputs` asks for."""
    from promisecheck.proofs.trace import format_trace, to_itf
    scn, text = shown.scenario, f"{shown.property}: {shown.message}"
    print(format_trace(scn, list(shown.states), list(shown.steps), text, tail=tail))
    if shown.loop is not None and shown.loop == len(shown.states) - 1:
        print(f"LASSO: no step is enabled in the last state (t={shown.states[-1].now}): the run "
              "stays there forever")
    elif shown.loop is not None:
        print(f"LASSO: the last state returns to state {shown.loop} (t={shown.states[shown.loop].now}, "
              f"in abstract time); steps {shown.loop}–{len(shown.steps) - 1} repeat forever")
    if wait_for:
        _print_wait_for(scn, shown.states[-1])
    if outputs.trace is not None:
        doc = to_itf(scn, list(shown.states), list(shown.steps), text, scenario_args, shown.loop)
        print(f"trace written to {write_trace(outputs.trace, doc)}")
    if outputs.timeline is not None:
        from promisecheck.cli.timeline import draw_timeline
        from promisecheck.model.simulate import Run
        run = Run(scn, list(shown.states), list(shown.steps), status=f"violates {shown.property}")
        print(f"timeline written to {draw_timeline(run, outputs.timeline, loop=shown.loop)}")


def _print_wait_for(scn: Scenario, last: State) -> None:
    from promisecheck.properties.claims import wait_for_graph
    g = wait_for_graph(scn, last)
    if g.number_of_edges():
        print("wait-for edges in the last state: " + "; ".join(
            f"{g.nodes[a]['label']} → {g.nodes[b]['label']} ({d['why']})"
            for a, b, d in g.edges(data=True)))


def quiet_stdout() -> None:
    """After a broken pipe: send what is left of stdout to /dev/null, so that Python's final
    flush does not print a second error (the recipe of Python's signal documentation)."""
    try:
        fd = sys.stdout.fileno()
        os.dup2(os.open(os.devnull, os.O_WRONLY), fd)
    except (OSError, ValueError, AttributeError):
        pass
