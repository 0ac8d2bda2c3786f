"""What the engines that fork share about their processes."""
from __future__ import annotations

from typing import Iterable


def stop_processes(processes: Iterable, grace_s: float = 5.0) -> None:
    """Terminate every started process that is still running, then wait for each (at most
    `grace_s` seconds): called from a `finally`, so an answer, an error and Ctrl-C all leave
    no process behind."""
    for p in processes:
        if p.pid is not None and p.is_alive():
            p.terminate()
        if p.pid is not None:
            p.join(grace_s)


__all__ = ["stop_processes"]
