"""The world compiles, every finger actuator moves its own joints, and the scene steps without MuJoCo warnings."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from envs import constants as C
from envs.objects import PROXIES, get_object
from envs.robot.hand import HAND_ACTUATOR_SPECS, TENDONS
from envs.scene import build_scene


@pytest.mark.parametrize("name", sorted(PROXIES))
def test_scene_compiles_and_steps_quietly(name: str) -> None:
    model = build_scene(get_object(name))
    assert model.nu == len(C.TORSO_JOINTS) + len(C.NECK_JOINTS) + len(C.ARM_JOINTS) + len(C.HAND_ACTUATORS)
    hand_joints = [model.joint(i).name for i in range(model.njnt) if model.joint(i).name.startswith("r_hand_")]
    assert len(hand_joints) == 20
    assert model.opt.timestep == C.TIMESTEP
    data = mujoco.MjData(model)
    rng = np.random.default_rng(0)
    lo, hi = model.actuator_ctrlrange.T
    for _ in range(40):  # 1 s of noisy control
        data.ctrl[:] = np.clip(data.ctrl + rng.normal(0, 0.05, model.nu), lo, hi)
        mujoco.mj_step(model, data, nstep=5)
    assert not np.any(data.warning.number), "MuJoCo raised warnings"
    assert np.all(np.isfinite(data.qpos))


def _driven_joints(actuator: str) -> set[str]:
    kind, target, _, _ = HAND_ACTUATOR_SPECS[actuator]
    if kind == "joint":
        return {target}
    return {j for j, c in TENDONS[target] if c != 0.0}


@pytest.mark.parametrize("actuator", C.HAND_ACTUATORS)
def test_each_finger_actuator_moves_its_joints(actuator: str) -> None:
    model = build_scene(get_object("004_sugar_box"))
    data = mujoco.MjData(model)
    aid = model.actuator(actuator).id
    lo, hi = model.actuator_ctrlrange[aid]
    hand = [model.joint(i).name for i in range(model.njnt) if model.joint(i).name.startswith("r_hand_")]
    start_target = lo if actuator != "r_thumb_oppose" else hi
    data.ctrl[aid] = start_target
    mujoco.mj_step(model, data, nstep=100)
    before = {j: data.joint(j).qpos[0] for j in hand}
    data.ctrl[aid] = hi if actuator != "r_thumb_oppose" else lo
    mujoco.mj_step(model, data, nstep=300)
    moved = {j for j in hand if abs(data.joint(j).qpos[0] - before[j]) > 0.05}
    driven = _driven_joints(actuator)
    assert driven & moved, f"{actuator} moved none of {driven}"
    assert moved <= driven, f"{actuator} also moved {moved - driven}"
