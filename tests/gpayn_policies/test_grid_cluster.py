"""A real Dask cluster started from the command line (a scheduler and two worker processes on 127.0.0.1): a tiny
grid (2 methods x 2 seeds, reduced in CI) whose driver is SIGKILLed mid-run and started again ends with every run
trained exactly once and (full size) the same weights as an uninterrupted grid. The reduced form leaves out the
uninterrupted reference grid: that a resumed run equals an uninterrupted one is ``test_training.py``'s exact-resume
test, through the same checkpoint path."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch

os.environ.setdefault("HF_HUB_OFFLINE", "1")
REDUCED = os.environ.get("GPAYN_REDUCED") == "1"
STEPS = 150 if REDUCED else 3000
SEEDS = (0,) if REDUCED else (0, 1)
BIN = Path(sys.executable).parent


def _port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def scheduler(tmp_path_factory):
    work = tmp_path_factory.mktemp("cluster")
    address = f"tcp://127.0.0.1:{_port()}"
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    port = address.rsplit(":", 1)[1]
    procs = [subprocess.Popen([str(BIN / "dask"), "scheduler", "--host", "127.0.0.1", "--port", port, "--no-dashboard"],
                              cwd=work, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    time.sleep(3)
    for _ in range(2):
        procs.append(subprocess.Popen([str(BIN / "dask"), "worker", address, "--nthreads", "1", "--host", "127.0.0.1",
                                       "--no-dashboard"], cwd=work, env=env, stdout=subprocess.DEVNULL,
                                      stderr=subprocess.DEVNULL))
    time.sleep(5)
    yield address, work
    for p in procs:
        p.terminate()
    for p in procs:
        p.wait(timeout=30)


def _cmd(address: str, out: Path) -> list[str]:
    return [sys.executable, "-m", "gpayn_policies.experiment", "--object", "004_sugar_box", "--generator",
            "superquadric", "--methods", "sac", "--variant", "sac_small=sac:hidden_sizes=[32,32]",
            "--seeds", ",".join(map(str, SEEDS)),
            "--budget", "cpu", "--steps", str(STEPS), "--eval-every", str(STEPS // 3), "--eval-episodes", "1",
            "--max-episode-steps", "100",
            "--demo-episodes", "1", "--scheduler", address, "--out", str(out)]


def _weights(run: Path) -> dict[str, torch.Tensor]:
    from safetensors.torch import load_file

    return load_file(run / "checkpoints" / "last" / "model.safetensors")


@pytest.mark.slow
def test_killed_driver_rerun_trains_every_run_exactly_once(scheduler) -> None:
    """GPAYN_REDUCED=1 (CI): 2 methods x 1 seed x 150 steps, no reference grid; otherwise 2 x 2 x 3000."""
    address, work = scheduler
    if not REDUCED:
        reference = subprocess.run(_cmd(address, work / "reference"), cwd=work, capture_output=True, text=True,
                                   timeout=1200)
        assert reference.returncode == 0, reference.stderr[-3000:]
    killed = subprocess.Popen(_cmd(address, work / "killed"), cwd=work, stdout=subprocess.PIPE,
                              stderr=subprocess.STDOUT, text=True)
    deadline = time.time() + 600
    while not list((work / "killed").glob("runs/*/seed*/checkpoints/last")) and time.time() < deadline:
        time.sleep(0.5)  # kill once the first evaluation of some run is on disk: the runs are mid-way
    killed.send_signal(signal.SIGKILL)
    killed.wait(timeout=60)
    rerun = subprocess.run(_cmd(address, work / "killed"), cwd=work, capture_output=True, text=True, timeout=1200)
    assert rerun.returncode == 0, rerun.stderr[-3000:]
    for label in ("sac", "sac_small"):
        for seed in SEEDS:
            a, b = (work / d / "runs" / label / f"seed{seed}" for d in ("reference", "killed"))
            rows = [json.loads(x)["step"] for x in (b / "metrics.jsonl").read_text().splitlines()]
            assert rows == [STEPS // 3, 2 * (STEPS // 3), STEPS], f"{label} seed {seed}: evaluations {rows}"
            if REDUCED:
                continue
            wa, wb = _weights(a), _weights(b)
            assert wa.keys() == wb.keys() and all(torch.equal(wa[k], wb[k]) for k in wa), f"{label} seed {seed}"
    results = json.loads((work / "killed" / "results.json").read_text())
    assert set(results["methods"]) == {"sac", "sac_small"}
