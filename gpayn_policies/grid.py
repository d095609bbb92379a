"""The experiment grid on Dask: each (object x generator pair, method, seed) run is one task.

Each pair's demo dataset is collected once, by a task that the pair's runs depend on; the demo pipeline is run
once on the pair's evaluation states by another (``gpayn_policies.pipeline_eval``), beside the collection. A run
task starts the training CLI in a subprocess (its own torch threads, its own log) that resumes from its last
checkpoint when there is one, so the same command again skips finished runs and continues interrupted ones; a
killed driver or worker loses at most one evaluation interval of the runs in flight (the training process dies with
its worker). A failed run is retried once, then reported with its error while the others go on. Paper-budget runs
declare the worker resource ``GPU=1``, so on a mixed cluster they only land on GPU workers.

Without ``--scheduler`` a ``LocalCluster`` bound to 127.0.0.1 starts with one single-threaded worker process per
run slot; with it, the same tasks go to that cluster (``dask scheduler`` + ``dask worker``s, dask-jobqueue, ...).
The workers must see the same checkout and output folder (a shared file system on a cluster).
"""

from __future__ import annotations

import ctypes
import fcntl
import json
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from envs.errors import GpaynError


@dataclass(frozen=True)
class RunSpec:
    """One training run of the grid."""

    obj: str
    generator: str
    label: str
    """Method name or ``--variant`` label (its folder and its name in tables and plots)."""
    seed: int
    config: dict = field(hash=False, compare=False)
    """The full training config (``experiment.train_config``)."""

    @property
    def pair(self) -> str:
        return f"{self.obj}__{self.generator}"

    def folder(self, pair_dirs: dict[str, Path]) -> Path:
        """``<pair folder>/runs/<label>/seed<k>``."""
        return pair_dirs[self.pair] / "runs" / self.label / f"seed{self.seed}"


class RunFailed(GpaynError):
    """A training run exited with an error (after its retry)."""


try:
    _PRCTL = ctypes.CDLL(None, use_errno=True).prctl  # resolved here: the child must not load libraries
except (OSError, AttributeError):  # not Linux
    _PRCTL = None


def _die_with_parent() -> None:  # pragma: no cover - runs in the child between fork and exec
    """Linux: SIGKILL the training process when the worker that started it dies (no orphaned runs)."""
    if _PRCTL is not None:
        _PRCTL(1, signal.SIGKILL)  # PR_SET_PDEATHSIG


def evaluated_step(run: Path) -> int:
    """The env step of the run's last evaluation (0 before the first)."""
    path = run / "metrics.jsonl"
    lines = path.read_text().splitlines() if path.is_file() else []
    return int(json.loads(lines[-1])["step"]) if lines else 0


def finished(run: Path, steps: int) -> bool:
    """The run's last evaluation reached ``steps``."""
    return evaluated_step(run) >= steps


# --- tasks (module-level: Dask workers import them) --------------------------------------------------------------
def collect_task(obj: str, generator: str, episodes: int, processes: int, seed: int, root: str, clip: bool) -> dict:
    """Collect (or reuse) a pair's demo dataset with ``processes`` collection workers; returns its demo success rate
    and mean successful length."""
    from gpayn_policies.experiment import ensure_dataset

    ensure_dataset(obj, generator, episodes, processes, seed, Path(root), clip=clip)
    return dataset_summary(Path(root))


def dataset_summary(root: Path) -> dict:
    """Demo success rate, mean length of the successful demos and the episode count of a dataset."""
    from gpayn_data.metadata import episodes as episode_table

    eps = episode_table(root=root)
    ok = eps["success"].astype(bool)
    return {"demo_success": float(ok.mean()), "demo_mean_length": float(eps.loc[ok, "length"].mean()) if ok.any()
            else float("nan"), "episodes": len(eps)}


def pipeline_task(key: dict) -> dict:
    """The demo pipeline on a pair's evaluation states (``pipeline_eval.pipeline_key``): its ``results.json`` entry."""
    from gpayn_policies.pipeline_eval import run_pipeline

    return run_pipeline(key, progress=False)


def train_task(config: dict, run: str, dataset: dict | None = None) -> dict:
    """Train (or resume) one run through the training CLI; ``dataset`` (the collect task's result) only orders it
    after the collection. Returns the seconds it took and the env steps it trained (fewer than the run's own when it
    resumed, so the driver's ETA does not take a resumed run's tail for a whole run). Raises ``RunFailed`` with the
    log's last lines on a non-zero exit."""
    folder = Path(run)
    folder.mkdir(parents=True, exist_ok=True)
    t0 = time.time()
    # One training process per run folder: a task left running by a killed driver (a scheduler lets running tasks
    # finish) holds the lock; the same run submitted again waits for it and then finds it finished.
    with (folder / ".lock").open("w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        start = evaluated_step(folder)
        if start >= int(config["steps"]):
            return {"run": run, "seconds": 0.0, "steps": 0}
        cfg_path = folder / "experiment_train.yaml"
        cfg_path.write_text(yaml.safe_dump(config))
        cmd = [sys.executable, "-m", "gpayn_policies.train", "--config", str(cfg_path)]
        if (folder / "checkpoints" / "last").exists():
            cmd.append("--resume")
        with (folder / "train.log").open("a") as log:
            code = subprocess.run(cmd, stdout=log, stderr=subprocess.STDOUT, preexec_fn=_die_with_parent).returncode
    if code != 0:
        tail = [x for x in (folder / "train.log").read_text().splitlines() if x.strip() and "step/s" not in x][-3:]
        raise RunFailed(f"{folder}: training exited with code {code}: {' | '.join(tail)}")
    return {"run": run, "seconds": time.time() - t0, "steps": int(config["steps"]) - start}


# --- the driver ---------------------------------------------------------------------------------------------------
def start_client(scheduler: str | None, slots: int, gpu: bool):  # noqa: ANN201 - a distributed.Client
    """A client of ``scheduler``, or of a new local cluster on 127.0.0.1 with ``slots`` worker processes."""
    from distributed import Client, LocalCluster

    if scheduler:
        return Client(scheduler, timeout="30s")
    resources = None
    if gpu:
        import torch

        if not torch.cuda.is_available():
            raise GpaynError("the paper budget's runs need GPU workers and this machine has no CUDA device; "
                             "start a cluster with GPU workers (`dask worker --resources GPU=1`) and pass --scheduler")
        slots = min(slots, torch.cuda.device_count())
        resources = {"GPU": 1}
    cluster = LocalCluster(n_workers=slots, threads_per_worker=1, processes=True, host="127.0.0.1",
                           dashboard_address=None, resources=resources, silence_logs=50)
    return Client(cluster)


@dataclass
class GridOutcome:
    """What happened to each run: finished (including skipped), or its error."""

    done: list[RunSpec] = field(default_factory=list)
    failed: dict[RunSpec, str] = field(default_factory=dict)
    datasets: dict[str, dict] = field(default_factory=dict)
    pipelines: dict[str, dict] = field(default_factory=dict)
    """Per pair asked for: the demo pipeline's entry, or ``{"error": ...}``."""


def run_grid(client, runs: list[RunSpec], datasets: dict[str, dict], pair_dirs: dict[str, Path],  # noqa: ANN001
             gpu: bool, progress: Callable[[str], None] = print, poll_s: float = 30.0,
             pipelines: dict[str, dict] | None = None) -> GridOutcome:
    """Submit the collections, the demo pipelines and the runs not finished yet; wait, printing progress; return
    the outcome.

    ``datasets`` maps a pair to the ``collect_task`` arguments, ``pair_dirs`` to its output folder, ``pipelines`` to
    the ``pipeline_task`` key of each pair whose pipeline entry is missing or stale (it needs no GPU)."""
    from distributed import wait

    outcome = GridOutcome()
    collect = {pair: client.submit(collect_task, *args.values(), key=f"collect-{pair}", retries=1, pure=False)
               for pair, args in datasets.items()}
    pipe = {pair: client.submit(pipeline_task, key, key=f"pipeline-{pair}", retries=1, pure=False)
            for pair, key in (pipelines or {}).items()}
    resources = {"GPU": 1} if gpu else None
    todo: dict = {}
    for spec in runs:
        if finished(spec.folder(pair_dirs), int(spec.config["steps"])):
            outcome.done.append(spec)
            continue
        future = client.submit(train_task, spec.config, str(spec.folder(pair_dirs)), collect[spec.pair], retries=1,
                               resources=resources, pure=False,
                               key=f"train-{spec.pair}-{spec.label}-seed{spec.seed}")
        todo[future] = spec
    skipped, t0, durations = len(outcome.done), time.time(), []
    progress(f"{len(runs)} runs: {skipped} already finished, {len(todo)} to run")
    pending = set(todo)
    while pending:
        try:
            done, pending = wait(pending, timeout=poll_s, return_when="FIRST_COMPLETED")
        except TimeoutError:  # nothing finished within poll_s: report progress anyway
            done = set()
        for future in done:
            spec = todo[future]
            try:
                result = future.result()
                if result["steps"] > 0:  # seconds per whole run, scaled up from a resumed run's tail
                    durations.append(result["seconds"] * int(spec.config["steps"]) / result["steps"])
                outcome.done.append(spec)
            except Exception as exc:  # noqa: BLE001 - reported, the other runs go on
                outcome.failed[spec] = " ".join(str(exc).split())
                progress(f"  FAILED {spec.pair} {spec.label} seed {spec.seed}: {outcome.failed[spec]}")
        keys = {f.key for f in pending}
        workers = client.scheduler_info().get("workers", {})
        # a worker is handed a little more than it can run at once: count at most its threads as running
        running = sum(min(sum(k in keys for k in tasks), workers.get(w, {}).get("nthreads", 1))
                      for w, tasks in client.processing().items())
        slots = max(1, sum(w.get("nthreads", 1) for w in workers.values()))
        eta = ""
        if durations:
            left = (sum(durations) / len(durations)) * (len(pending) / min(slots, max(len(pending), 1)))
            eta = f", ETA {left / 60:.0f} min"
        progress(f"  runs finished {len(outcome.done) - skipped} / running {running} / queued "
                 f"{len(pending) - running} (failed {len(outcome.failed)}), {(time.time() - t0) / 60:.1f} min{eta}")
    for into, futures in ((outcome.datasets, collect), (outcome.pipelines, pipe)):
        for pair, future in futures.items():
            try:
                into[pair] = future.result()
            except Exception as exc:  # noqa: BLE001
                into[pair] = {"error": " ".join(str(exc).split())}
    return outcome
