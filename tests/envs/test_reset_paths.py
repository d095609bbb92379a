"""The cheaper reset gives the same resets as before.

Today's reset renders the generators' depth and segmentation in one pass (skipping meshes outside the view), runs
the IK's QP through ``QPStep`` and reuses the chosen candidate's reachability solve as the env's reset IK. The
old path (``one_pass_render``, ``reuse_check_ik``, ``ArmIK.fast_qp`` off) must give the same object pose, grasp
proposal, post-reset state and IK warm start bit for bit, and the same steps after; ``true_pose`` resets (no
rendering, so the same on any machine) also match values recorded from the code before these changes (7b75afd).
"""

from __future__ import annotations

import os

import mujoco
import numpy as np
import pytest

from envs import ICubGraspEnv
from envs.perception.camera import _any_green_blue

REDUCED = os.environ.get("GPAYN_REDUCED") == "1"
SEEDS = (0, 1, 2) if REDUCED else tuple(range(8))
OBJECTS = ("004_sugar_box", "006_mustard_bottle") if REDUCED else ("004_sugar_box", "006_mustard_bottle",
                                                                     "010_potted_meat_can", "021_bleach_cleanser")
GENERATORS = ("superquadric", "vgn", "true_pose")


def _env(obj: str, generator: str, old: bool) -> ICubGraspEnv:
    env = ICubGraspEnv(object=obj, grasp_generator=generator)
    if old:
        env.one_pass_render = False
        env.reuse_check_ik = False
        env.ik.fast_qp = False
    if generator != "true_pose":
        try:
            env.camera.depth(env.data)
        except Exception as exc:  # noqa: BLE001 - any renderer failure means "no offscreen GL here"
            env.close()
            pytest.skip(f"offscreen rendering unavailable ({exc}); set MUJOCO_GL=egl")
    return env


def _state(env: ICubGraspEnv, info: dict) -> dict[str, np.ndarray]:
    p = env.proposal
    return {"object_init_pose": info["object_init_pose"], "position": p.position, "rotation": p.rotation,
            "score": np.array(p.score), "object_center": p.object_center, "qpos": env.data.qpos.copy(),
            "qvel": env.data.qvel.copy(), "ctrl": env.data.ctrl.copy(), "ik_qpos": env.ik.qpos,
            "target": np.concatenate([env._target_pos, env._target_ypr])}


@pytest.mark.parametrize("generator", GENERATORS)
@pytest.mark.parametrize("obj", OBJECTS)
def test_reset_equals_the_old_path(generator: str, obj: str) -> None:
    new, old = _env(obj, generator, old=False), _env(obj, generator, old=True)
    try:
        for seed in SEEDS:
            states = [_state(env, env.reset(seed=seed)[1]) for env in (new, old)]
            for key in states[0]:
                np.testing.assert_array_equal(states[0][key], states[1][key], err_msg=f"seed {seed}: {key}")
            actions = np.random.default_rng(seed).uniform(-1.0, 1.0, (5, 15)).astype(np.float32)
            for action in actions:
                obs = [env.step(action)[0] for env in (new, old)]
                for key in obs[0]:
                    np.testing.assert_array_equal(obs[0][key], obs[1][key], err_msg=f"seed {seed} step: {key}")
            np.testing.assert_array_equal(new.data.qpos, old.data.qpos)
            np.testing.assert_array_equal(new.ik.qpos, old.ik.qpos)
        if generator != "true_pose":  # the env's reset IK came from the checks
            assert new.ik.stats.resets < old.ik.stats.resets
    finally:
        new.close()
        old.close()


# true_pose resets of the code before the reset speed-ups (commit 7b75afd): grasp position, quaternion, full qpos.
RECORDED = {
    ("004_sugar_box", 0): (
        [-0.33050156812876536, -0.04451499810175299, 1.0539689692397007],
        [0.0, -0.12836694178184868, 0.9917267407192243, 0.0],
        [-0.07847892252304593, -0.001425938106478639, -0.07090451894099734, -0.50274605145966, -2.0648117808113916e-07,
         1.7456245828419693e-05, -1.2619958418766248, 0.03219206295881659, 1.458137692289646, 0.42360892710177434,
         0.4038898811996627, -0.06800521354001525, 0.43631946773438046, 1.5683008695908183, 0.01014846344894293,
         0.003854576623200642, 0.0033313075644910753, 0.0033118193150722505, 0.0125166245977523,
         0.0054018401747507735, 0.0038388788548139262, -7.560566051846253e-09, 0.01292548896812148,
         0.0053789414536279025, 0.0039637582016752325, -0.0032870813205164383, 0.1028364248334505,
         0.10013127189499765, 0.10004762635310395, -0.003469881787428585, 0.10220908297936052, 0.10003640424004127,
         0.10002971949827234, -0.33630383126790026, -0.04604265724722805, 0.9959842651624705, 0.9917267407192243,
         -9.113548403976226e-16, 1.508668273079528e-14, 0.12836694178184868]),
    ("004_sugar_box", 3): (
        [-0.38463903586691695, -0.014162080982062886, 1.0539689692397007],
        [0.0, 0.06576478982583044, 0.9978351529281599, 0.0],
        [-0.3489876741283925, -0.002662442139099624, -1.023377765190887, -0.5017918570121382, -0.0009066749827250371,
         -0.00014284378672764356, -0.7114765072960816, 0.8092177449411883, 1.7280353725151696, 0.10073827494586177,
         -0.6688102527926095, -0.26287637711756723, 0.4363642327908118, 1.5673625779132432, 0.00996441560013993,
         0.004356987442945042, 0.0034641731031348636, 0.0038466637217097355, 0.012698210270416028,
         0.005114932543183408, 0.003828374716212032, 8.629345336765682e-09, 0.012558348954097099,
         0.005311988009451654, 0.0037894827529076328, -0.0027152618838401548, 0.10266206481326112,
         0.10009419656914041, 0.09972471583121441, -0.0028573046565785274, 0.10201763060377028, 0.09996583772185769,
         0.0997460791846376, -0.39058713577594034, -0.013374611952705572, 0.9959842651621439, 0.06576478982583044,
         -7.20981153721731e-15, 1.87632286171075e-15, 0.9978351529281599]),
    ("006_mustard_bottle", 1): (
        [-0.341104286758812, 0.09992892481179479, 1.1529689660173135],
        [0.0, -0.43756672824329473, 0.899185942024484, 0.0],
        [0.28619941720164144, -0.005008517396086271, -0.22399706042389328, -0.5052274106285042, 0.0002348208234593534,
         5.9172900483578134e-05, -0.03932274082450737, 2.173142618716355, 0.13256624119803986, 1.5747475946923741,
         -0.47881900860389515, -0.07277585851189704, -0.34538005669152777, 1.5675259691431709, 0.009558191165897949,
         0.0037709143984087875, 0.003366041497809184, 0.005433825127031859, 0.011515384222819862,
         0.0052370193739425894, 0.0042241165295455975, 2.0552361189889224e-09, 0.012231415564638321,
         0.005359042078487072, 0.004070523336137544, -0.002234114626886176, 0.10278463689769199,
         0.10018743143389139, 0.09999647098015292, -0.0024263039640598926, 0.10215200749801687, 0.10012459282105728,
         0.0999966615931245, -0.3488148688147534, 0.09008732250594079, 1.045484263060931, 0.8991859099237731,
         5.219650607591747e-07, 1.0726213226117187e-06, 0.4375667942076214]),
}


@pytest.mark.parametrize(("obj", "seed"), list(RECORDED))
def test_true_pose_reset_equals_the_recorded_old_code(obj: str, seed: int) -> None:
    position, quaternion, qpos = RECORDED[(obj, seed)]
    env = ICubGraspEnv(object=obj, grasp_generator="true_pose")
    try:
        _, info = env.reset(seed=seed)
        np.testing.assert_allclose(info["grasp_position"], position, rtol=0, atol=1e-12)
        np.testing.assert_allclose(info["grasp_quaternion"], quaternion, rtol=0, atol=1e-12)
        np.testing.assert_allclose(env.data.qpos, qpos, rtol=0, atol=1e-6)  # physics: float noise across machines
    finally:
        env.close()


@pytest.mark.render
def test_one_pass_depth_and_segmentation_equal_the_two_passes() -> None:
    """On reset and mid-episode states, and with the arm thrown through the camera's view (so that meshes are
    and are not skipped), the one-pass images equal ``depth()`` and ``segmentation()``."""
    env = _env("004_sugar_box", "superquadric", old=False)
    cam, m, d = env.camera, env.model, env.data
    rng = np.random.default_rng(0)
    try:
        states = 0
        for seed in range(3):
            env.reset(seed=seed)
            for k in range(8):
                if k < 4:
                    for _ in range(5):
                        env.step(rng.uniform(-1.0, 1.0, 15).astype(np.float32))
                else:
                    d.qpos[env._ik_qadr] += rng.normal(0.0, 0.6, len(env._ik_qadr))
                    mujoco.mj_forward(m, d)
                depth, seg, rgb = cam.depth(d), cam.segmentation(d), cam.rgb(d)
                depth1, seg1 = cam.depth_and_segmentation(d)
                np.testing.assert_array_equal(cam.rgb(d), rgb)  # the skipped meshes are back in the next scene
                depth2, mask2 = cam.depth_and_geom_mask(d, env._is_object_geom)
                np.testing.assert_array_equal(depth1, depth)
                np.testing.assert_array_equal(seg1, seg)
                assert seg1.dtype == seg.dtype and depth1.dtype == depth.dtype
                np.testing.assert_array_equal(depth2, depth)
                np.testing.assert_array_equal(mask2, env._is_object_geom[np.clip(seg, 0, None)] & (seg >= 0))
                states += 1
        assert states == 24
    finally:
        env.close()


def test_any_green_blue_is_the_plain_check() -> None:
    rng = np.random.default_rng(0)
    for i in range(500):
        image = np.zeros((12, 16, 3), np.uint8)
        image[..., 0] = rng.integers(0, 256, (12, 16))
        if i % 2:
            image[rng.integers(0, 12), rng.integers(0, 16), rng.integers(0, 3)] = rng.integers(1, 256)
        assert _any_green_blue(image) == bool(image[..., 1:].any())
        assert _any_green_blue(image[:, :15]) == bool(image[:, :15, 1:].any())  # the non-word-aligned path


def test_point_cloud_equals_the_full_image_computation() -> None:
    """``object_point_cloud`` converts and tests only the masked pixels: the same points (and random subsets) as
    converting the whole depth image to float64 and masking its finite, positive pixels, as it did before."""
    from envs.perception.camera import depth_to_points
    from envs.perception.pointcloud import object_point_cloud

    rng = np.random.default_rng(0)
    depth = rng.uniform(0.2, 1.5, (48, 64)).astype(np.float32)
    mask = rng.random((48, 64)) < 0.3
    depth.flat[rng.choice(np.flatnonzero(mask), 30, replace=False)] = [np.nan] * 10 + [np.inf] * 10 + [0.0] * 10
    cam_pos, cam_rot = np.array([0.1, -0.2, 1.3]), np.linalg.qr(rng.normal(size=(3, 3)))[0]
    full = depth.astype(np.float64)
    valid = mask & np.isfinite(full) & (full > 0.0)
    reference = depth_to_points(full, valid, cam_pos, cam_rot)
    np.testing.assert_array_equal(object_point_cloud(depth, mask, cam_pos, cam_rot), reference)
    sub = object_point_cloud(depth, mask, cam_pos, cam_rot, max_points=100, noise_std=0.01,
                             rng=np.random.default_rng(1))
    ref_rng = np.random.default_rng(1)
    expected = reference[ref_rng.choice(len(reference), size=100, replace=False)]
    np.testing.assert_array_equal(sub, expected + ref_rng.normal(0.0, 0.01, size=expected.shape))
