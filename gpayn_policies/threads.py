"""Thread budget of a training run: one torch thread for the learner by default, one per env worker process.

Torch's default (one intra-op thread per core) makes two runs started side by side on a 2-core machine fight over
the cores: measured 26-28 env steps/s each instead of 250-290 (half the time in the kernel). The learner's small
matmuls gain little from a second thread, while the env processes need the cores; so the default is 1 thread, and
BLAS/OpenMP in the env workers (inherited through the environment) is pinned to 1 as well. ``--threads N`` gives the
learner N threads (e.g. a large GPU-less paper-size network on an otherwise idle machine).
"""

from __future__ import annotations

import contextlib
import os

import torch

from envs.make import SINGLE_THREAD_VARS


def configure_threads(threads: int | None = None) -> int:
    """Set the learner's torch threads (default 1) and single-threaded BLAS for env workers; returns the count."""
    n = 1 if threads is None else int(threads)
    for var in SINGLE_THREAD_VARS:  # read by the spawned env processes at start-up; a user's explicit value is kept
        os.environ.setdefault(var, "1")
    torch.set_num_threads(n)
    with contextlib.suppress(RuntimeError):  # already set, or parallel work already started in this process
        torch.set_num_interop_threads(1)
    return n
