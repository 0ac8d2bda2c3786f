"""Ctrl-C during `check` ends the run (issue 10): z3 takes the SIGINT and cancels its query,
and that answer, and every later one of the solver, must never be used.  The verdicts reached
so far are printed, the open properties are unknown ("interrupted"), the exit code is 2."""
from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

from promisecheck.properties.claims import PROPERTIES

PROMISECHECK = Path(sys.executable).with_name("promisecheck")


def _interrupt_after(argv: list[str], line: str, limit: float = 120.0
                     ) -> tuple[int, str, str]:
    """Run promisecheck, send SIGINT once stderr shows `line`; (exit code, stdout, stderr)."""
    proc = subprocess.Popen([str(PROMISECHECK), *argv], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    seen: list[str] = []
    start = time.monotonic()
    try:
        for got in proc.stderr:
            seen.append(got)
            if line in got:
                proc.send_signal(signal.SIGINT)
                break
            assert time.monotonic() - start < limit, ("no", line, seen)
        out, err = proc.communicate(timeout=limit)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    return proc.returncode, out, "".join(seen) + err


def test_sigint_during_bmc_prints_the_table_and_exits_unknown() -> None:
    code, out, err = _interrupt_after(
        ["check", "--engine", "bmc", "xenonite", "--robots", "2", "--containers", "2", "--depth",
         "30"], "depth   2")
    assert "Traceback" not in err, err[-2000:]
    assert code == 2, (code, out[-1000:], err[-1000:])
    rows = [ln for ln in out.splitlines() if ln.startswith("  ")]
    assert len(rows) == len(PROPERTIES) and all("interrupted" in r for r in rows), out
    assert "violated" not in out and "counterexample rejected" not in out, out


def test_a_ctrl_c_wrapped_by_ctypes_is_an_interrupt(monkeypatch) -> None:
    """A SIGINT that lands while ctypes converts a z3 call's arguments comes out as
    ctypes.ArgumentError, not KeyboardInterrupt (seen once in four runs of the test above):
    bmc treats it as the interrupt it is; any other ArgumentError is not swallowed."""
    import ctypes

    import pytest

    from promisecheck.proofs import bmc as bmc_module
    from promisecheck.proofs.verdict import INTERRUPTED, UNKNOWN
    from promisecheck.scenarios.catalogue import entry

    def interrupted(*_args, **_kw):
        raise ctypes.ArgumentError("argument 2: <class 'KeyboardInterrupt'>: ")
    monkeypatch.setattr(bmc_module.Unrolling, "check", interrupted)
    got = bmc_module.bmc(entry("scenario1").scenario(), PROPERTIES, depth=3)
    assert {(v.status, v.reason) for v in got.values()} == {(UNKNOWN, INTERRUPTED)}

    def broken(*_args, **_kw):
        raise ctypes.ArgumentError("argument 1: <class 'TypeError'>: wrong type")
    monkeypatch.setattr(bmc_module.Unrolling, "check", broken)
    with pytest.raises(ctypes.ArgumentError):
        bmc_module.bmc(entry("scenario1").scenario(), PROPERTIES, depth=3)


def test_sigint_during_auto_prints_the_table_and_exits_unknown() -> None:
    """The default engine (auto: two processes): Ctrl-C to the command ends both, prints
    every property as interrupted (none was decided this early) and exits 2."""
    code, out, err = _interrupt_after(
        ["check", "xenonite", "--robots", "2", "--containers", "2", "--depth", "30"], "decided 0/")
    assert "Traceback" not in err, err[-2000:]
    assert code == 2, (code, out[-1000:], err[-1000:])
    rows = [ln for ln in out.splitlines() if ln.startswith("  ")]
    assert len(rows) == len(PROPERTIES) and all("interrupted" in r for r in rows), out
