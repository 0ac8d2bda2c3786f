"""Sweeps on a real Dask cluster (dask.distributed LocalCluster, two worker processes, no mock)
give the same records as the local process pool (docs/sweeps.md).  Needs the [cluster] extra."""
from __future__ import annotations

import importlib
import json
from pathlib import Path

import pytest

distributed = pytest.importorskip("distributed")
cli = importlib.import_module("promisecheck.cli.main")
XENONITE_2X2 = ["xenonite", "--robots", "2", "--containers", "2"]


@pytest.fixture(scope="module")
def cluster():
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as c:
        yield c


def _verdicts(path: Path) -> dict[str, dict]:
    """Each point's record without the seconds (the only field that may differ)."""
    out = {}
    for line in path.read_text().splitlines():
        rec = json.loads(line)
        rec.pop("seconds")
        for v in rec["verdicts"].values():
            v.pop("seconds")
        out[rec["key"]] = rec
    return out


def _sweep(capsys, tmp_path: Path, name: str, where: list[str], *argv: str) -> dict[str, dict]:
    out = tmp_path / name
    code = cli.main(["sweep", *XENONITE_2X2, *argv, "--out", str(out), *where])
    _, err = capsys.readouterr()
    assert code in (0, 1), (code, err)
    assert err.count("\n[") + err.startswith("[") >= 1, err      # progress as jobs finish
    return _verdicts(out)


def _same_on_cluster_and_pool(capsys, tmp_path, cluster, *argv: str) -> dict[str, dict]:
    on_cluster = _sweep(capsys, tmp_path, "cluster.jsonl",
                        ["--cluster", cluster.scheduler_address], *argv)
    on_pool = _sweep(capsys, tmp_path, "pool.jsonl", ["--workers", "2"], *argv)
    assert on_cluster == on_pool, (sorted(on_cluster), sorted(on_pool))
    return on_cluster


def test_twenty_points_at_depth_0_equal_on_cluster_and_pool(capsys, tmp_path, cluster) -> None:
    got = _same_on_cluster_and_pool(capsys, tmp_path, cluster, "--depth", "0",
                                    "--property", "lifecycle_legal",
                                    "--param", "robots=1..2", "--param", "pending_timeout=0..9")
    assert len(got) == 20, len(got)
    assert {v["status"] for r in got.values() for v in r["verdicts"].values()} == \
        {"no counterexample up to depth"}, got


@pytest.mark.slow
def test_twenty_points_at_depth_1_equal_on_cluster_and_pool(capsys, tmp_path, cluster) -> None:
    got = _same_on_cluster_and_pool(capsys, tmp_path, cluster, "--depth", "1",
                                    "--property", "promises_kept", "--property", "lifecycle_legal",
                                    "--param", "offset[DELIVER:1]=0..9", "--param", "robots=1..2")
    assert len(got) == 20, len(got)


def test_an_unreachable_scheduler_is_bad_input(capsys, tmp_path) -> None:
    code = cli.main(["sweep", "promise-late", "--property", "promises_kept", "--depth", "1",
                     "--param", "offset[START-MACHINE:0]=5", "--cluster", "tcp://127.0.0.1:9"])
    _, err = capsys.readouterr()
    assert code == 3 and len(err.strip().splitlines()) == 1, (code, err)
