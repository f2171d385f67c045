"""``caftrack bench --executor dask`` on a real cluster: a ``dask scheduler`` and two ``dask worker``
processes on 127.0.0.1. The workers return their results and the client writes them, so a
cluster without a shared folder loses nothing.

Where the machine allows it (``unshare`` of a mount namespace, e.g. as root on Linux) each
worker runs with the client's folder hidden under an empty tmpfs, exactly as on a cluster whose
nodes do not see the client's disk: anything a worker wrote there would vanish with it. Either
way the workers get a folder of their own (``--local-directory`` and working directory), which
must hold no results afterwards."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

from caftrack.cli import main
from test_bench_resume import boxes_files

from synthetic import write_dataset

TRACKERS = "opencv-kcf,opencv-mosse"
SEQS = "SynA,SynB,SynC"


def _can_hide() -> bool:
    if not shutil.which("unshare") or not sys.platform.startswith("linux"):
        return False
    probe = subprocess.run(["unshare", "-m", "--propagation", "private", "sh", "-c", "mount -t tmpfs tmpfs /mnt"],
                           capture_output=True)
    return probe.returncode == 0


def _hidden(cmd: list[str], hide: Path) -> list[str]:
    """``cmd`` in a private mount namespace where ``hide`` is an empty tmpfs."""
    return ["unshare", "-m", "--propagation", "private", "sh", "-c", 'mount -t tmpfs tmpfs "$0" && exec "$@"',
            str(hide), *cmd]


def test_workers_return_results_and_the_client_writes_them(tmp_path):
    from dask.distributed import Client  # dask[distributed] is a dependency: no skip

    data = write_dataset(tmp_path / "data", n_frames=15)
    client_dir, worker_dir = tmp_path / "client", tmp_path / "worker"
    client_dir.mkdir()
    worker_dir.mkdir()
    runs = client_dir / "runs"
    marker = client_dir / "on-the-client-only"
    marker.write_text("the workers of a cluster without a shared folder do not see this file\n")
    hide = _can_hide()
    sched_file = worker_dir / "scheduler.json"
    dask = [sys.executable, "-m", "dask"]
    env = {**os.environ, "DASK_DISTRIBUTED__WORKER__DAEMON": "False"}
    procs = [subprocess.Popen([*dask, "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                               "--scheduler-file", str(sched_file)], cwd=worker_dir, env=env,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        deadline = time.time() + 60
        while not sched_file.is_file() and time.time() < deadline:
            time.sleep(0.1)
        for k in range(2):
            cmd = [*dask, "worker", "--scheduler-file", str(sched_file), "--host", "127.0.0.1", "--nworkers", "1",
                   "--nthreads", "1", "--no-dashboard", "--local-directory", str(worker_dir / f"w{k}")]
            procs.append(subprocess.Popen(_hidden(cmd, client_dir) if hide else cmd, cwd=worker_dir, env=env,
                                          stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        address = json.loads(sched_file.read_text())["address"]
        with Client(address, timeout="60s") as c:
            c.wait_for_workers(2, timeout=120)
            seen = c.run(os.path.exists, str(marker))
        if hide:
            assert list(seen.values()) == [False, False]  # the workers cannot see the client's folder

        args = ["bench", "--root", str(data), "--subset", SEQS, "--trackers", TRACKERS, "--seeds", "2",
                "--attributes", str(data / "attributes.tsv"), "--no-progress"]
        assert main([*args, "--out", str(runs), "--executor", "dask", "--scheduler", address]) == 0
    finally:
        for p in procs[::-1]:
            p.terminate()
        for p in procs[::-1]:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()

    local = tmp_path / "local"
    assert main([*args, "--out", str(local)]) == 0
    got = boxes_files(runs)
    assert len(got) == 12 and got == boxes_files(local)  # every result reached the client, byte for byte
    man = json.loads((runs / "manifest.json").read_text())
    assert man["executor"] == "dask" and man["invocations"][-1]["ran"] == 12 and not man["invocations"][-1]["failed"]
    for t in TRACKERS.split(","):
        for s in SEQS.split(","):
            rec = json.loads((runs / t / "seed-1" / f"{s}.job.json").read_text())
            assert rec["fingerprint"]["sequence"]["name"] == s and rec["frames"] == 15
    left = [p for p in worker_dir.rglob("*")
            if p.suffix in (".txt", ".csv", ".partial") or p.name.endswith(".job.json")]
    assert left == []  # the workers wrote no results of their own
    if not hide:  # everything else held, but the workers could see the client's folder
        pytest.skip("could not hide the client's folder from the workers (no unshare): the 'no shared folder' "
                    "property is unchecked")
