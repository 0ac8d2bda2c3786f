"""A value as JSON that keeps what Python's == sees: dataclass type names, tuple vs list, dict
and frozenset contents (in a canonical order), int vs float.  tests/test_scenario_files.py uses it
to compare today's scenario specs with the frozen ones in tests/reference/scenario_snapshots.json."""
from __future__ import annotations

import dataclasses
import hashlib
import json
from typing import Any


def _key(x: Any) -> str:
    return json.dumps(x, sort_keys=True)


ADDED_SINCE_SNAPSHOT: dict[str, tuple[str, ...]] = {
    "Options": ("til_planning", "latency"),
    "Plan": ("til_needs",),
}
"""Dataclass fields added after the snapshots were frozen.  Each is encoded only when it
differs from its default, so a scenario that does not use it still matches its snapshot and
one that does is reported as changed."""


def _shown(x: Any, f: dataclasses.Field) -> bool:
    return not (f.name in ADDED_SINCE_SNAPSHOT.get(type(x).__name__, ())
                and getattr(x, f.name) == f.default)


def encode(x: Any) -> Any:
    if dataclasses.is_dataclass(x) and not isinstance(x, type):
        return {"$type": type(x).__name__,
                **{f.name: encode(getattr(x, f.name)) for f in dataclasses.fields(x)
                   if _shown(x, f)}}
    if isinstance(x, tuple):
        return {"$tuple": [encode(y) for y in x]}
    if isinstance(x, list):
        return [encode(y) for y in x]
    if isinstance(x, (set, frozenset)):
        return {"$frozenset": sorted((encode(y) for y in x), key=_key)}
    if isinstance(x, dict):
        return {"$dict": sorted(([encode(k), encode(v)] for k, v in x.items()), key=_key)}
    if x is None or isinstance(x, (bool, int, float, str)):
        return x
    raise TypeError(f"snapshot_codec cannot encode {type(x).__name__}: {x!r:.80}")


def decode_knobs(d: dict) -> dict:
    """The Mini knobs of a snapshot (an encoded dict of names, tuples of names, flags and ints)
    back as keyword arguments."""
    def plain(v: Any) -> Any:
        return tuple(v["$tuple"]) if isinstance(v, dict) and "$tuple" in v else v
    return {k: plain(v) for k, v in d["$dict"]}


def field_hashes(x: Any) -> dict[str, str]:
    """A dataclass's fields, each as the sha256 of its canonical encoding: a compact fingerprint
    that still says which field changed."""
    return {f.name: hashlib.sha256(_key(encode(getattr(x, f.name))).encode()).hexdigest()
            for f in dataclasses.fields(x)}
