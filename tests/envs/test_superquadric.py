"""Superquadric fitting and the ``superquadric`` grasp generator, on synthetic shapes, real YCB meshes, the env's
proxies and the rendered env (no mocks), including the fit's analytic Jacobian against SciPy's finite differences;
plus the point-cloud ``vgn`` generator in the rendered env."""

from __future__ import annotations

import copy
import dataclasses
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from envs import constants as C
from envs.errors import GpaynError
from envs.grasping import NoGraspFound, available_generators, make_generator
from envs.grasping.base import GraspScene, is_reachable
from envs.grasping.superquadric import SuperquadricGenerator, scene_cloud
from envs.grasping.superquadric_fit import fit_superquadric
from envs.grasping.superquadric_grasps import grasp_candidates
from envs.grasping.superquadric_residuals import FitProblem, FitSettings
from envs.grasping.superquadric_shape import Superquadric
from envs.objects import PROXIES, Part
from envs.perception.pointcloud import EmptyPointCloud, object_point_cloud
from envs.rotations import quat_to_matrix

CAMERA = np.array([0.0, -0.17, 1.40])
"""Roughly where the head camera is when the arm is at its initial pose."""
PLACE_XY = (-0.35, 0.05)


def _relative_axis_errors(fit: Superquadric, half_extents: np.ndarray) -> np.ndarray:
    truth = np.sort(half_extents)
    return np.abs(np.sort(fit.axes) - truth) / truth


def _place_on_table(points: np.ndarray, normals: np.ndarray, height: float, yaw: float,
                    one_side: bool) -> tuple[np.ndarray, np.ndarray]:
    """Resting-frame samples -> world, standing on the table; optionally only faces turned towards the camera."""
    rot = Rotation.from_euler("z", yaw).as_matrix()
    center = np.array([*PLACE_XY, C.TABLE_TOP_Z + height / 2.0])
    pts, nrm = points @ rot.T + center, normals @ rot.T
    if one_side:
        pts = pts[np.einsum("ij,ij->i", nrm, CAMERA - pts) > 0.0]
    return pts, center


# --- (a) synthetic ---------------------------------------------------------------------------------------------

@pytest.mark.parametrize(("axes", "eps"), [((0.03, 0.05, 0.08), (0.4, 0.8)), ((0.02, 0.06, 0.04), (1.0, 1.0)),
                                           ((0.05, 0.025, 0.035), (0.15, 0.3))])
def test_fit_recovers_synthetic_superquadric(axes: tuple, eps: tuple) -> None:
    rng = np.random.default_rng(3)
    truth = Superquadric(np.array([0.12, -0.2, 1.3]), Rotation.from_euler("xyz", [0.3, -0.5, 1.1]).as_matrix(),
                         np.array(axes), np.array(eps))
    fit = fit_superquadric(truth.sample_surface(3000, rng), table_z=None)
    assert np.all(_relative_axis_errors(fit, truth.axes) < 0.05), (fit.axes, truth.axes)
    assert np.linalg.norm(fit.center - truth.center) < 0.005
    assert fit.residual < 0.002


def test_superquadric_support_matches_surface_samples() -> None:
    sq = Superquadric(np.zeros(3), Rotation.from_euler("z", 0.4).as_matrix(), np.array([0.03, 0.05, 0.08]),
                      np.array([0.5, 0.7]))
    pts = sq.sample_surface(20000)
    for d in (np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0]), np.array([0.6, 0.0, 0.8])):
        assert sq.support(d) == pytest.approx((pts @ d).max(), rel=0.02)
    assert np.allclose(sq.inside_outside(pts), 1.0, atol=1e-6)
    assert np.allclose(sq.radial_distance(pts), 0.0, atol=1e-9)


# --- (b) real YCB meshes ----------------------------------------------------------------------------------------

def _mesh_samples(path: Path, n: int = 12000) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Surface samples and normals in the mesh's resting frame (OBB-aligned, the file's up axis as z, as
    ``envs.objects.import_mesh`` does), and the OBB half-extents."""
    trimesh = pytest.importorskip("trimesh")
    mesh = trimesh.load(path, force="mesh")
    to_obb = np.linalg.inv(mesh.bounding_box_oriented.primitive.transform)
    mesh.apply_transform(to_obb)
    up = to_obb[:3, :3][:, 2]
    z = int(np.argmax(np.abs(up)))
    perm = [a for a in (0, 1, 2) if a != z] + [z]
    flip = np.array([1.0, -1.0, -1.0]) if up[z] < 0 else np.ones(3)
    pts, faces = trimesh.sample.sample_surface(mesh, n, seed=0)
    return pts[:, perm] * flip, mesh.face_normals[faces][:, perm] * flip, mesh.extents[perm] / 2.0


YCB_CASES = [
    ("004_sugar_box_textured.obj", False), ("004_sugar_box_textured.obj", True),
    ("006_mustard_bottle_textured.obj", False),
    ("010_potted_meat_can_textured.gltf", False), ("010_potted_meat_can_textured.gltf", True),
]


@pytest.mark.parametrize(("filename", "one_side"), YCB_CASES)
def test_fit_on_ycb_mesh_matches_bounding_box(filename: str, one_side: bool, ycb_mesh_dir: Path) -> None:
    """Semi-axes within 15 % of the OBB half-extents and centre within 1 cm of the OBB centre.

    The mustard bottle is checked on its whole surface only: from one side the far half of its tapering body is
    never seen, so a one-view fit is up to ~17 % thin across it (the generator still centres it within ~5 mm).
    """
    path = ycb_mesh_dir / filename
    if not path.is_file():
        pytest.skip(f"{path} not available (needs ../shared/data)")
    pts, normals, half = _mesh_samples(path)
    errors, centre_errors = [], []
    for yaw in (0.0, 2.0):
        cloud, center = _place_on_table(pts, normals, 2 * half[2], yaw, one_side)
        fit = fit_superquadric(cloud)
        errors.append(_relative_axis_errors(fit, half))
        centre_errors.append(np.linalg.norm(fit.center - center))
    assert np.max(errors) < 0.15, np.round(errors, 3)
    assert np.max(centre_errors) < 0.01, centre_errors


# --- (c) the env's proxies ---------------------------------------------------------------------------------------

def _part_mesh(part: Part):  # noqa: ANN202 - trimesh type
    import trimesh

    s = np.asarray(part.size)
    if part.type == "box":
        mesh = trimesh.creation.box(extents=2 * s)
    elif part.type == "cylinder":
        mesh = trimesh.creation.cylinder(radius=s[0], height=2 * s[1], sections=48)
    else:
        raise NotImplementedError(part.type)
    tf = np.eye(4)
    tf[:3, :3], tf[:3, 3] = quat_to_matrix(part.quat), part.pos
    return mesh.apply_transform(tf)


def _inside_part(part: Part, pts: np.ndarray, margin: float = 1e-4) -> np.ndarray:
    local = (pts - np.asarray(part.pos)) @ quat_to_matrix(part.quat)
    s = np.asarray(part.size)
    if part.type == "box":
        return np.all(np.abs(local) < s - margin, axis=1)
    return (np.hypot(local[:, 0], local[:, 1]) < s[0] - margin) & (np.abs(local[:, 2]) < s[1] - margin)


def _proxy_samples(name: str, n: int = 8000) -> tuple[np.ndarray, np.ndarray]:
    """Samples of the outer surface of a compound proxy (points inside another part dropped), with normals."""
    trimesh = pytest.importorskip("trimesh")
    parts = PROXIES[name].parts
    meshes = [_part_mesh(p) for p in parts]
    area = sum(m.area for m in meshes)
    pts, nrm = [], []
    for i, mesh in enumerate(meshes):
        s, faces = trimesh.sample.sample_surface(mesh, int(n * mesh.area / area) + 10, seed=i)
        outer = ~np.any([_inside_part(q, s) for j, q in enumerate(parts) if j != i] or [np.zeros(len(s), bool)],
                        axis=0)
        pts.append(s[outer])
        nrm.append(mesh.face_normals[faces][outer])
    return np.vstack(pts), np.vstack(nrm)


@pytest.mark.parametrize("name", sorted(PROXIES))
@pytest.mark.parametrize("one_side", [False, True])
def test_fit_on_proxy_surface_matches_extents(name: str, one_side: bool) -> None:
    """Semi-axes within 15 % of the proxy's half-extents; centre within 1 cm of its origin (the box centre).

    The drill is not convex (barrel on a handle on a battery), so its box centre is not where one superquadric
    centres itself: 1.5 cm there.
    """
    obj = PROXIES[name]
    pts, normals = _proxy_samples(name)
    cloud, center = _place_on_table(pts, normals, obj.extents[2], 0.6, one_side)
    fit = fit_superquadric(cloud)
    half = np.asarray(obj.extents) / 2.0
    assert np.all(_relative_axis_errors(fit, half) < 0.15), (fit.axes, half)
    assert np.linalg.norm(fit.center - center) < (0.015 if name == "035_power_drill" else 0.01)
    assert fit.bottom_z == pytest.approx(C.TABLE_TOP_Z, abs=0.003)


# --- (d) the rendered env ------------------------------------------------------------------------------------------

ENV_CASES = [("superquadric", "004_sugar_box"), ("superquadric", "006_mustard_bottle"),
             ("superquadric", "010_potted_meat_can"), ("superquadric", "021_bleach_cleanser"),
             ("vgn", "004_sugar_box"), ("vgn", "010_potted_meat_can")]


def _make_env(generator: str, obj: str):  # noqa: ANN202
    import envs

    env = envs.ICubGraspEnv(object=obj, grasp_generator=generator)
    try:
        env.camera.depth(env.data)
    except Exception as exc:  # noqa: BLE001 - any renderer failure means "no offscreen GL here"
        env.close()
        pytest.skip(f"offscreen rendering unavailable ({exc}); set MUJOCO_GL=egl")
    return env


def _check_env_proposal(env, generator: str) -> None:  # noqa: ANN001
    """The reset's proposal is reachable (grasp and 10 cm pre-grasp), faces the object, and centres it."""
    _, info = env.reset(seed=0)
    p = env.proposal
    assert p.generator == generator and info["grasp_generator"] == generator
    scene = GraspScene(env.model, env.data, env.object, env.ik, env._arm_q0.copy(), np.random.default_rng(0))
    assert is_reachable(scene, p.position, p.rotation)
    assert is_reachable(scene, p.pregrasp_position(0.10), p.rotation)
    to_center = p.object_center - p.position
    assert p.rotation[:, 2] @ (to_center / np.linalg.norm(to_center)) > 0.5
    assert np.linalg.norm(p.object_center - info["object_init_pose"][:3]) < 0.02
    assert np.allclose(p.rotation.T @ p.rotation, np.eye(3), atol=1e-9) and np.linalg.det(p.rotation) > 0
    assert p.extras["grasp_width"] <= 0.08 and p.extras["grasp_kind"] in ("top", "side")
    assert p.elapsed_s > 0.0


@pytest.mark.render
@pytest.mark.parametrize(("generator", "obj"), ENV_CASES)
def test_env_proposal_is_reachable_and_faces_the_object(generator: str, obj: str) -> None:
    env = _make_env(generator, obj)
    try:
        _check_env_proposal(env, generator)
        extras = env.proposal.extras
        if generator == "superquadric":
            sq = extras["superquadric"]
            assert np.allclose(sq["center"], env.proposal.object_center)
            assert len(sq["axes"]) == 3 and len(sq["eps"]) == 2
        else:
            assert extras["scorer"] == "geometric" and extras["grasp_kind"] == "top"
    finally:
        env.close()


@pytest.mark.parametrize("name", ["superquadric", "vgn"])
def test_generators_are_registered(name: str) -> None:
    assert name in available_generators()
    assert make_generator(name).name == name


def test_vgn_weights_demand_the_real_network(tmp_path: Path, caplog: pytest.LogCaptureFixture) -> None:
    from envs.grasping.pointcloud_vgn import VgnGenerator

    with pytest.raises(GpaynError, match="not found"):
        VgnGenerator(weights=tmp_path / "missing.pth")
    weights = tmp_path / "vgn_conv.pth"
    weights.write_bytes(b"not a real network")
    with pytest.raises(GpaynError, match="VGN"):
        VgnGenerator(weights=weights)
    with caplog.at_level("INFO", logger="envs.grasping.pointcloud_vgn"):
        VgnGenerator()
    assert "geometric" in caplog.text


def test_vgn_pinches_close_across_the_narrow_side() -> None:
    from envs.grasping.pointcloud_vgn import object_center, pinch_candidates

    trimesh = pytest.importorskip("trimesh")
    mesh = _part_mesh(Part("box", (0.0225, 0.088, 0.046)))  # the lying sugar box
    pts, faces = trimesh.sample.sample_surface(mesh, 20000, seed=0)
    cloud, true_center = _place_on_table(pts, mesh.face_normals[faces], 0.092, 0.5, one_side=True)
    center = object_center(cloud)
    assert np.linalg.norm(center - true_center) < 0.003
    best = pinch_candidates(cloud, center)[0]
    narrow = Rotation.from_euler("z", 0.5).as_matrix()[:, 0]
    # The hand's closing axis (x) along the box's narrow axis, palm down.
    assert abs(best.rotation[:, 0] @ narrow) > 0.95
    assert best.rotation[:, 2] @ np.array([0.0, 0.0, -1.0]) > 0.99
    assert best.width == pytest.approx(0.045, abs=0.004)


def test_candidates_prefer_top_down_for_low_and_lateral_for_tall_objects() -> None:
    def box(height: float) -> Superquadric:
        return Superquadric(np.array([-0.35, 0.0, C.TABLE_TOP_Z + height / 2]), np.eye(3),
                            np.array([0.025, 0.05, height / 2]), np.array([0.1, 0.1]))

    low, tall = grasp_candidates(box(0.09)), grasp_candidates(box(0.22))
    assert low[0].kind == "top" and tall[0].kind == "side"
    # Fingers along the narrow (5 cm) side, never across the 10 cm one (wider than the hand's span).
    assert all(c.width <= 0.08 for c in low + tall)
    assert low[0].width == pytest.approx(0.05, abs=1e-3)
    for c in low + tall:
        assert np.allclose(c.rotation.T @ c.rotation, np.eye(3), atol=1e-9) and np.linalg.det(c.rotation) > 0


# --- (e) the analytic Jacobian of the fit, against SciPy's finite differences -----------------------------------

def _central_differences(fun, x: np.ndarray, step: float = 1e-7) -> np.ndarray:  # noqa: ANN001
    cols = []
    for i in range(len(x)):
        dx = np.zeros_like(x)
        dx[i] = step
        cols.append((fun(x + dx) - fun(x - dx)) / (2 * step))
    return np.column_stack(cols)


@pytest.mark.parametrize(("resting", "table_offset"), [(True, 0.0), (False, 0.01), (False, -0.03), (False, None)])
def test_fit_jacobian_matches_finite_differences(resting: bool, table_offset: float | None) -> None:
    """Every column of the residuals' Jacobian, at poses away from the optimum: resting (yaw) and free (rotation
    vector), with the table term active (the shape dips through the table), flat (above it) and absent.

    Points outside the surface weigh as much as inside ones here: the weight's step at the surface is a kink that
    finite differences straddle."""
    rng = np.random.default_rng(5)
    truth = Superquadric(np.array([-0.3, 0.05, 0.9]), Rotation.from_euler("xyz", [0.2, -0.4, 0.9]).as_matrix(),
                         np.array([0.03, 0.05, 0.07]), np.array([0.4, 0.8]))
    pts = truth.sample_surface(400, rng)
    table_z = None if table_offset is None else float(pts[:, 2].min()) + table_offset
    for trial in range(3):
        rot0 = Rotation.random(random_state=trial).as_matrix()
        problem = FitProblem(np.vstack([pts.T, np.ones(len(pts))]), rot0, table_z, resting,
                              float(pts[:, 2].max()), FitSettings(outside_weight=1.0))
        n_rot = 1 if resting else 3
        x = np.concatenate([truth.center + rng.normal(0.0, 0.01, 3), rng.uniform(-1.0, 1.0, n_rot),
                            rng.uniform(0.02, 0.08, 3), rng.uniform(0.2, 1.8, 2)])
        jac, num = problem.jacobian(x), _central_differences(problem.residuals, x)
        scale = np.abs(num).max(axis=0) + 1e-9
        assert np.all(np.abs(jac - num).max(axis=0) / scale < 1e-5), np.abs(jac - num).max(axis=0) / scale


def _recorded_fit_clouds() -> dict[str, tuple[np.ndarray, float | None]]:
    rng = np.random.default_rng(11)
    box = Superquadric(np.array([-0.35, 0.05, C.TABLE_TOP_Z + 0.08]), Rotation.from_euler("z", 0.6).as_matrix(),
                       np.array([0.045, 0.025, 0.08]), np.array([0.2, 0.3]))
    pts = box.sample_surface(4000, rng)
    resting = pts[(pts - box.center)[:, :2] @ (CAMERA - box.center)[:2] > 0.0]  # the half facing the camera
    free = Superquadric(np.array([0.1, -0.2, 1.2]), Rotation.from_euler("xyz", [0.3, -0.5, 1.1]).as_matrix(),
                        np.array([0.03, 0.05, 0.07]), np.array([0.6, 0.9]))
    return {"resting": (resting, C.TABLE_TOP_Z), "free": (free.sample_surface(2000, rng), None)}


RECORDED_FITS = {
    "resting": {"center": [-0.3482252280, 0.0486904544, 1.0300019078],
                "rotation": [[0.8253129610, -0.5646755851, 0.0], [0.5646755851, 0.8253129610, 0.0], [0.0, 0.0, 1.0]],
                "axes": [0.0445108913, 0.0228214369, 0.0799718681], "eps": [0.2018788769, 0.2250364423]},
    "free": {"center": [0.1000008976, -0.1999995672, 1.1999986696],
             "rotation": [[0.9156791705, 0.3980304495, 0.0557083299], [-0.3069889635, 0.7821288469, -0.5422474003],
                          [-0.2594020683, 0.4794228073, 0.8383700488]],
             "axes": [0.0499514179, 0.0299753253, 0.0699704042], "eps": [0.5981340327, 0.8970887358]},
}
"""Fits of ``_recorded_fit_clouds`` by the fit as it was before the analytic Jacobian (SciPy's finite differences,
commit 796fadf)."""

FIT_TOLERANCE = {"center": 1e-5, "axes": 1e-5, "eps": 1e-5, "residual": 1e-5, "rotation": 1e-4}
"""Largest differences allowed [m for lengths]. The analytic and the finite-difference Jacobians lead SciPy to the
same optimum: on the env's clouds within 2e-7 m, exponents within 1e-6, rotation matrix entries within 5e-6 (the yaw
of a nearly square footprint is the least determined parameter)."""


@pytest.mark.parametrize("name", sorted(RECORDED_FITS))
def test_fit_matches_the_recorded_finite_difference_fit(name: str) -> None:
    """The fitted shape has not changed: same parameters as the finite-difference fit recorded on fixed clouds."""
    points, table_z = _recorded_fit_clouds()[name]
    fit = fit_superquadric(points, table_z=table_z)
    for key, expected in RECORDED_FITS[name].items():
        np.testing.assert_allclose(getattr(fit, key), expected, rtol=0.0, atol=FIT_TOLERANCE[key], err_msg=key)


class _ReferenceComparingGenerator(SuperquadricGenerator):
    """The superquadric generator, which on each scene it is asked about also proposes from a fit on SciPy's
    finite-difference Jacobian (the reference) from the very same view and random stream, and keeps the clouds."""

    def __init__(self) -> None:
        super().__init__()
        self.reference = SuperquadricGenerator(jac="2-point")
        self.clouds: list[np.ndarray] = []
        self.pairs: list[tuple[object, object]] = []

    @staticmethod
    def _outcome(generator: SuperquadricGenerator, scene: GraspScene) -> object:
        try:
            return generator.propose(scene)
        except NoGraspFound as exc:
            return exc

    def propose(self, scene: GraspScene):  # noqa: ANN201
        self.clouds.append(scene_cloud(scene, self.name))
        reference = self._outcome(self.reference, dataclasses.replace(scene, rng=copy.deepcopy(scene.rng)))
        outcome = self._outcome(SuperquadricGenerator(), scene)
        self.pairs.append((reference, outcome))
        if isinstance(outcome, NoGraspFound):
            raise outcome
        return outcome


@pytest.mark.render
@pytest.mark.parametrize(("obj", "seed"), [("004_sugar_box", 3), ("006_mustard_bottle", 1),
                                           ("010_potted_meat_can", 1), ("021_bleach_cleanser", 0)])
def test_analytic_jacobian_fit_matches_the_finite_difference_fit_in_the_env(obj: str, seed: int) -> None:
    """On the env's rendered clouds (every reset attempt, some of which find no reachable grasp), the fit (centre,
    rotation, semi-axes, exponents) equals the finite-difference reference fit within ``FIT_TOLERANCE``, and so
    does the grasp proposal made from it."""
    env = _make_env("superquadric", obj)
    try:
        env.generator = generator = _ReferenceComparingGenerator()
        env.reset(seed=seed)
    finally:
        env.close()
    assert generator.pairs
    for cloud in generator.clouds:
        fit, reference_fit = fit_superquadric(cloud), fit_superquadric(cloud, jac="2-point")
        for key, tolerance in FIT_TOLERANCE.items():
            np.testing.assert_allclose(getattr(fit, key), getattr(reference_fit, key), rtol=0.0, atol=tolerance,
                                       err_msg=key)
    for reference, outcome in generator.pairs:
        if isinstance(reference, NoGraspFound):
            assert isinstance(outcome, NoGraspFound), outcome
            continue
        assert not isinstance(outcome, NoGraspFound), outcome
        ref_sq, new_sq = reference.extras["superquadric"], outcome.extras["superquadric"]
        for key, tolerance in FIT_TOLERANCE.items():
            np.testing.assert_allclose(new_sq[key], ref_sq[key], rtol=0.0, atol=tolerance, err_msg=key)
        for key in ("grasp_kind", "n_points", "candidates", "candidates_checked"):
            assert outcome.extras[key] == reference.extras[key], key
        np.testing.assert_allclose(outcome.position, reference.position, rtol=0.0, atol=FIT_TOLERANCE["center"])
        np.testing.assert_allclose(outcome.rotation, reference.rotation, rtol=0.0, atol=FIT_TOLERANCE["rotation"])
        assert outcome.extras["grasp_width"] == pytest.approx(reference.extras["grasp_width"],
                                                              abs=FIT_TOLERANCE["axes"])
        assert outcome.score == pytest.approx(reference.score, abs=1e-3)


# --- (f) empty clouds --------------------------------------------------------------------------------------------

def test_empty_cloud_raises_clear_errors() -> None:
    depth = np.full((48, 64), 0.5)
    with pytest.raises(EmptyPointCloud, match="no valid depth pixels"):
        object_point_cloud(depth, np.zeros_like(depth, dtype=bool), np.zeros(3), np.eye(3))
    mask = np.zeros_like(depth, dtype=bool)
    mask[10, 10] = True
    with pytest.raises(EmptyPointCloud):
        object_point_cloud(np.zeros_like(depth), mask, np.zeros(3), np.eye(3))  # masked but no depth
    with pytest.raises(EmptyPointCloud, match="at least"):
        fit_superquadric(np.zeros((0, 3)))
    assert issubclass(EmptyPointCloud, GpaynError)


def test_point_cloud_noise_and_downsampling() -> None:
    depth = np.full((48, 64), 0.5)
    mask = np.ones_like(depth, dtype=bool)
    clean = object_point_cloud(depth, mask, np.zeros(3), np.eye(3))
    assert clean.shape == (48 * 64, 3) and np.allclose(clean[:, 2], -0.5)  # MuJoCo cameras look along -z
    few = object_point_cloud(depth, mask, np.zeros(3), np.eye(3), max_points=100, noise_std=0.01,
                             rng=np.random.default_rng(0))
    assert few.shape == (100, 3) and 0.005 < np.std(few[:, 2]) < 0.02


@pytest.mark.parametrize("generator", ["superquadric", "vgn"])
def test_generator_turns_empty_view_into_no_grasp_found(generator: str) -> None:
    import envs

    env = envs.ICubGraspEnv(object="010_potted_meat_can", grasp_generator=generator)
    try:
        def empty_view() -> tuple[np.ndarray, np.ndarray]:
            depth = np.ones((C.CAMERA_HEIGHT, C.CAMERA_WIDTH))
            return depth, np.zeros_like(depth, dtype=bool)

        scene = GraspScene(env.model, env.data, env.object, env.ik, env._arm_q0.copy(), np.random.default_rng(0),
                           render_depth=empty_view)
        with pytest.raises(NoGraspFound, match="no valid depth pixels"):
            env.generator.propose(scene)
        scene.render_depth = None
        with pytest.raises(GpaynError, match="MUJOCO_GL"):
            env.generator.propose(scene)
    finally:
        env.close()
