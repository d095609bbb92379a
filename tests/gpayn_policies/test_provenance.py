"""The software record of cards and results: read back from real card files, old cards without one tolerated."""

from __future__ import annotations

import json
from pathlib import Path

import mujoco
import numpy as np

from gpayn_policies.provenance import describe, distinct, read_software, software_versions


def test_versions_are_the_installed_ones() -> None:
    v = software_versions()
    assert v["mujoco"] == mujoco.__version__ and v["numpy"] == np.__version__
    assert v["gpayn"] != "not installed" and v["python"].count(".") == 2 and v["cpu"]


def test_a_card_without_a_record_reads_as_none_and_is_left_out(tmp_path: Path) -> None:
    old = tmp_path / "old.md"
    old.write_text('---\nlibrary: "gpayn"\nmethod: "sac"\n---\n\n# sac\nsoftware: not front matter\n')
    new = tmp_path / "new.md"
    record = {"python": "3.11.7", "mujoco": "4.2.0"}
    new.write_text(f'---\nlibrary: "gpayn"\nsoftware: {json.dumps(record)}\n---\n\n# sac\n')
    (tmp_path / "plain.md").write_text("# no front matter\n")
    assert read_software(old) is None and read_software(tmp_path / "plain.md") is None
    assert read_software(new) == record
    other = {**record, "mujoco": "3.3.7"}
    assert distinct([None, record, record, other, None]) == [record, other]
    assert describe([]).startswith("software: not recorded")
    assert describe([record]) == "software: python 3.11.7, mujoco 4.2.0"
    assert describe([record, other]).startswith("software (2 different sets among the runs): ")
