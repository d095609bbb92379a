"""Every row of the table in ``docs/reliability.md`` (every CLI x a damaged file, a missing dataset or input, a bad
option value) runs as a subprocess here (two at a time): its exit code and its stderr, exactly one ``error: ...``
line, must be the table's. The table is the one source of truth: a row added there is tested here.

In the table, ``DS`` is an intact 2-episode dataset, ``DAMAGED`` a copy whose data file is cut in half, ``MISSING`` a
path that does not exist, ``OUT`` a fresh output path, ``CHECKPOINT`` a folder with a ``model.safetensors`` and
``BAD_MESH`` an OBJ file with a line that is not numbers; ``...`` in an expected line stands for any text. A
``GPAYN_*_AT=POINT:N`` word before ``python`` arms an injected fault (``gpayn_data/faults.py``): a full disk, a kill.
"""

from __future__ import annotations

import os
import re
import shlex
import shutil
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

DOC = Path(__file__).resolve().parents[1] / "docs" / "reliability.md"
PLACEHOLDERS = ("DAMAGED", "MISSING", "CHECKPOINT", "BAD_MESH", "OUT", "DS")
ROW = re.compile(r"^\| `((?:[A-Z_]+=\S+ )*python -m [^`]+)` \| ([^|]+) \| (\d+) \| (`+) ?(error: .*?) ?\4 \|$")
"""A row: command (``VAR=value`` words before ``python`` go to its environment: an injected fault), fault, exit code,
the stderr line."""


def table_rows() -> list[tuple[str, str, int, str]]:
    """(command, fault, exit code, expected stderr line) of every row of the doc's table."""
    rows = [(m[1], m[2].strip(), int(m[3]), m[5]) for line in DOC.read_text().splitlines() if (m := ROW.match(line))]
    assert len(rows) >= 30, f"{DOC}: the bad-input table has only {len(rows)} rows"
    return rows


@pytest.fixture(scope="module")
def inputs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    from gpayn_data.collect import main as collect

    base = tmp_path_factory.mktemp("bad_input")
    ds = base / "ds"
    assert collect(["--repo", "local/tiny", "--root", str(ds), "--generator", "true_pose", "--max-episode-steps", "10",
                    "--episodes", "2"]) == 0
    damaged = base / "damaged"
    shutil.copytree(ds, damaged)
    data = damaged / "data/chunk-000/file-000.parquet"
    data.write_bytes(data.read_bytes()[: data.stat().st_size // 2])
    (base / "checkpoint").mkdir()
    (base / "checkpoint/model.safetensors").write_bytes(b"")
    (base / "bad_mesh.obj").write_text("v 0 0 0\nv 0 1 x\nf 1 2 3\n")
    return {"DS": ds, "DAMAGED": damaged, "CHECKPOINT": base / "checkpoint", "BAD_MESH": base / "bad_mesh.obj"}


def _substitute(text: str, paths: dict[str, Path], regex: bool = False) -> str:
    """Replace the placeholders (whole words) by their paths; in ``regex`` mode the rest is matched literally and
    ``...`` matches anything."""
    parts = re.split(r"\b(" + "|".join(PLACEHOLDERS) + r")\b", text)
    out = []
    for i, part in enumerate(parts):
        if i % 2:
            out.append(re.escape(str(paths[part])) if regex else str(paths[part]))
        else:
            out.append(".*".join(map(re.escape, part.split("..."))) if regex else part)
    return "".join(out)


def _run(command: str, paths: dict[str, Path]) -> subprocess.CompletedProcess:
    words = shlex.split(_substitute(command, paths))
    start = words.index("python")
    faults = dict(w.split("=", 1) for w in words[:start])
    argv = [sys.executable, *words[start + 1:]]
    env = {k: v for k, v in os.environ.items() if k not in ("GPAYN_KILL_AT", "GPAYN_FAIL_AT", "GPAYN_ENOSPC_AT")}
    # TQDM_DISABLE: a progress bar is not a message (a run stopped by a fault has drawn one on stderr)
    return subprocess.run(argv, capture_output=True, text=True, timeout=300, cwd=paths["OUT"].parent,
                          env={**env, "HF_HUB_OFFLINE": "1", "TQDM_DISABLE": "1", **faults})


@pytest.fixture(scope="module")
def outcomes(inputs: dict[str, Path], tmp_path_factory: pytest.TempPathFactory, request: pytest.FixtureRequest):
    """The selected rows' subprocesses, two at a time (start-up dominates, ~2-4 s each): command -> (its paths, the
    future of its finished process)."""
    selected = [item.callspec.params["command"] for item in request.session.items
                if getattr(item, "originalname", "") == "test_each_cli_answers_bad_input_with_the_documented_line"]
    pool = ThreadPoolExecutor(2)
    out = {}
    for command in selected:
        row = tmp_path_factory.mktemp("row")
        paths = {**inputs, "OUT": row / "out", "MISSING": row / "missing"}
        out[command] = (paths, pool.submit(_run, command, paths))
    yield out
    pool.shutdown(cancel_futures=True)


@pytest.mark.parametrize(("command", "fault", "code", "expected"), table_rows(),
                         ids=[f"{c.split('python -m ')[1].split()[0]} {f}" for c, f, _, _ in table_rows()])
def test_each_cli_answers_bad_input_with_the_documented_line(command: str, fault: str, code: int, expected: str,
                                                             outcomes: dict) -> None:
    paths, future = outcomes[command]
    proc = future.result()
    lines = proc.stderr.splitlines()
    assert proc.returncode == code, proc.stderr[-3000:]
    assert len(lines) == 1, proc.stderr[-3000:]
    assert re.fullmatch(_substitute(expected, paths, regex=True), lines[0]), (lines[0], expected)
