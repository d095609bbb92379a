"""Helpers of the fault tests: run a CLI with a fault armed (``gpayn_data/faults.py``) or SIGKILL it after a delay,
and compare what it wrote with what an uninterrupted run writes."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np

FAULT_VARS = ("GPAYN_KILL_AT", "GPAYN_FAIL_AT", "GPAYN_ENOSPC_AT")
DISK_FULL = re.compile(r"error: disk full writing (?P<path>.+) \((?P<free>[0-9.]+ [MG]B) free\): nothing finished "
                       r"was lost; free space and (?P<how>.+)")
"""The one line a full disk gets (``envs.errors.disk_full_line``)."""


def cli_env(**extra: str) -> dict[str, str]:
    """The environment of a CLI subprocess: offline, one torch thread, no progress bars, no fault unless given."""
    env = {k: v for k, v in os.environ.items() if k not in FAULT_VARS}
    return {**env, "HF_HUB_OFFLINE": "1", "OMP_NUM_THREADS": "1", "TQDM_DISABLE": "1", **extra}


def run_cli(module: str, argv: list[str], cwd: Path | None = None, **env: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", module, *argv], env=cli_env(**env), capture_output=True, text=True,
                          timeout=600, cwd=cwd)


def assert_disk_full(proc: subprocess.CompletedProcess, path: str | Path, how: str, only: bool = True) -> re.Match:
    """Exit 1 and the one disk-full line, last on stderr, naming ``path`` (a prefix of the file) and ``how`` to go
    on; no traceback and no other error line; ``only``: nothing else on stderr (``train`` logs its set-up first)."""
    assert proc.returncode == 1, proc.stderr[-3000:]
    lines = proc.stderr.splitlines()
    assert "Traceback" not in proc.stderr and lines, proc.stderr[-3000:]
    assert len(lines) == 1 if only else not any(line.startswith("error") for line in lines[:-1]), proc.stderr[-3000:]
    m = DISK_FULL.fullmatch(lines[-1])
    assert m, lines[-1]
    assert m["path"].startswith(str(path)), (m["path"], path)
    assert m["how"] == how, lines[0]
    return m


def run_and_kill(argv: list[str], after: float | None, marker: str = "", env: dict | None = None,
                 timeout: float = 600) -> tuple[int, bool, float]:
    """Run ``argv`` in a session of its own and SIGKILL the whole session (the process, its workers: a power cut)
    ``after`` seconds after ``marker`` first shows on its stderr (None: never). Returns (exit code, whether it was
    killed, seconds from the marker to the exit: the reference duration of a run that was not killed)."""
    if env is None:  # this environment (no fault armed), offline; progress bars on: the marker is one of them
        env = {**{k: v for k, v in os.environ.items() if k not in (*FAULT_VARS, "TQDM_DISABLE")}, "HF_HUB_OFFLINE": "1"}
    proc = subprocess.Popen(argv, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True)
    seen = threading.Event()
    err = bytearray()

    def read() -> None:
        assert proc.stderr is not None
        for chunk in iter(lambda: proc.stderr.read1(65536), b""):
            err.extend(chunk)
            if marker.encode() in err:
                seen.set()
        seen.set()  # exited without the marker

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    deadline = time.monotonic() + timeout
    seen.wait(timeout)
    t0 = time.monotonic()
    killed = False
    try:
        proc.wait(timeout=max(0.0, min(deadline - t0, after if after is not None else timeout)))
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
        if after is None:  # the run hung past ``timeout``
            raise
        killed = True
    elapsed = time.monotonic() - t0
    reader.join(10)
    if not killed and proc.returncode != 0:
        raise AssertionError(f"{argv} failed ({proc.returncode}): {err.decode(errors='replace')[-3000:]}")
    return proc.returncode, killed, elapsed


def kill_somewhere(argv: list[str], seed: int, duration: float, marker: str, reset) -> float:  # noqa: ANN001
    """SIGKILL ``argv`` at a seeded-random moment of a run that takes ``duration`` seconds after ``marker``. A run
    that finished first is started again with half the delay, after ``reset()`` removed what it wrote (a finished
    result resumes to itself: the test would prove nothing). Returns the delay of the kill that landed."""
    import random

    after = random.Random(seed).uniform(0.05, 0.95) * duration
    for _ in range(4):
        reset()
        _, killed, _ = run_and_kill(argv, after, marker)
        if killed:
            return after
        after /= 2
    raise AssertionError(f"{argv} always finished before the kill (last delay {after:.2f} s)")


def assert_same_dataset(a: Path, b: Path, close: tuple[str, ...] = ()) -> None:
    """Two datasets hold the same episodes: every frame column and every per-episode value (but the grasp planning
    time, which is wall-clock) are equal; the ``close`` columns to float32 rounding (CLIP features encoded with
    another thread count sum in another order)."""
    import pyarrow.parquet as pq

    from gpayn_data import episodes

    fa, fb = (pq.read_table(sorted((r / "data").glob("chunk-*/file-*.parquet"))).to_pandas() for r in (a, b))
    assert list(fa.columns) == list(fb.columns) and len(fa) == len(fb), (list(fa.columns), len(fa), len(fb))
    for col in fa.columns:
        va, vb = fa[col].to_numpy(), fb[col].to_numpy()
        if va.dtype == object and len(va) and not isinstance(va[0], str):
            va, vb = np.stack(va), np.stack(vb)
        if col in close:
            np.testing.assert_allclose(va, vb, rtol=0, atol=2e-5, err_msg=col)
        else:
            np.testing.assert_array_equal(va, vb, err_msg=col)
    ea, eb = (episodes(root=r).drop(columns="grasp_time_s") for r in (a, b))
    assert ea.to_dict("records") == eb.to_dict("records")


def assert_same_weights(a: Path, b: Path) -> None:
    """The final checkpoints of two training runs (their ``checkpoints/last``) hold identical tensors."""
    import torch
    from safetensors.torch import load_file

    ta, tb = (load_file(r / "checkpoints" / "last" / "model.safetensors") for r in (a, b))
    assert sorted(ta) == sorted(tb)
    for k in ta:
        assert torch.equal(ta[k], tb[k]), k
