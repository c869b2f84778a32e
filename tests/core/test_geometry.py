"""Geometry: pose algebra and the backproject/project round trip (property tests)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers.rigid_cases import NOT_RIGID as READER_CASES
from helpers.rigid_cases import with_rotation
from hypothesis import given, settings
from hypothesis import strategies as st

from obsgraph.core import (
    FormatError,
    Intrinsics,
    Pose,
    backproject,
    camera_pose_from_yaw_pitch,
    check_rigid,
    normalised_quaternion,
    project,
)

angles = st.floats(-math.pi, math.pi, allow_nan=False)
coords = st.floats(-50.0, 50.0, allow_nan=False)


@st.composite
def poses(draw: st.DrawFn) -> Pose:
    quat = np.array([draw(st.floats(-1, 1)) for _ in range(4)])
    if np.linalg.norm(quat) < 1e-3:
        quat = np.array([0.0, 0.0, 0.0, 1.0])
    return Pose.from_quaternion([draw(coords), draw(coords), draw(coords)], quat)


@given(poses(), poses(), poses())
def test_composition_is_associative(a: Pose, b: Pose, c: Pose) -> None:
    assert ((a @ b) @ c).is_close(a @ (b @ c), atol=1e-6)


@given(poses())
def test_inverse_composes_to_identity(a: Pose) -> None:
    assert (a @ a.inverse()).is_close(Pose.identity(), atol=1e-9)
    assert (a.inverse() @ a).is_close(Pose.identity(), atol=1e-9)


@given(poses(), st.lists(st.tuples(coords, coords, coords), min_size=1, max_size=10))
def test_transform_matches_matrix_product(a: Pose, points: list[tuple[float, float, float]]) -> None:
    pts = np.array(points)
    expected = (a.matrix @ np.c_[pts, np.ones(len(pts))].T).T[:, :3]
    np.testing.assert_allclose(a.transform(pts), expected, atol=1e-9)
    np.testing.assert_allclose(a.inverse().transform(a.transform(pts)), pts, atol=1e-7)


@given(poses())
def test_quaternion_round_trip(a: Pose) -> None:
    b = Pose.from_quaternion(a.translation, a.quaternion_xyzw())
    assert a.is_close(b, atol=1e-9)


@settings(max_examples=50)
@given(
    st.integers(8, 64),
    st.integers(8, 64),
    st.floats(30.0, 150.0),
    st.floats(0.1, 20.0),
)
def test_backproject_project_round_trip(width: int, height: int, hfov: float, depth_m: float) -> None:
    k = Intrinsics.from_hfov(width, height, hfov)
    rng = np.random.default_rng(width * 1000 + height)
    depth = (depth_m * rng.uniform(0.5, 1.5, size=(height, width))).astype(np.float32)
    depth[0, 0] = 0.0  # invalid pixel
    pts = backproject(depth, k)
    assert np.isnan(pts[0, 0]).all()
    uv, in_front = project(pts, k)
    valid = depth > 0
    assert in_front[valid].all()
    us, vs = np.meshgrid(np.arange(width) + 0.5, np.arange(height) + 0.5)
    np.testing.assert_allclose(uv[..., 0][valid], us[valid], atol=1e-3)
    np.testing.assert_allclose(uv[..., 1][valid], vs[valid], atol=1e-3)
    np.testing.assert_allclose(pts[..., 2][valid], depth[valid], rtol=1e-6)


@given(angles, st.floats(-1.2, 1.2))
def test_camera_pose_looks_along_yaw_and_pitch(yaw: float, pitch: float) -> None:
    pose = camera_pose_from_yaw_pitch([1.0, 2.0, 1.5], yaw, pitch)
    forward = pose.rotation[:, 2]
    expected = [math.cos(pitch) * math.cos(yaw), math.cos(pitch) * math.sin(yaw), math.sin(pitch)]
    np.testing.assert_allclose(forward, expected, atol=1e-9)
    # image "down" (camera y) never points up: no roll
    assert pose.rotation[2, 1] <= 1e-9
    assert np.isclose(np.linalg.det(pose.rotation), 1.0)


def test_intrinsics_from_hfov_and_matrix_agree() -> None:
    k = Intrinsics.from_hfov(1280, 1280, 120.0)
    assert k.fx == pytest.approx(369.5, abs=0.1)  # 3D-Mem's camera
    assert Intrinsics.from_matrix(k.matrix, 1280, 1280) == k
    assert k.hfov_deg == pytest.approx(120.0)
    half = k.scaled(640, 640)
    assert half.fx == pytest.approx(k.fx / 2) and half.cx == 320


@pytest.mark.parametrize(
    "bad",
    [
        lambda: Intrinsics.from_hfov(10, 10, 0.0),
        lambda: Intrinsics(0.0, 1.0, 1, 1, 4, 4),
        lambda: Intrinsics(1.0, 1.0, 1, 1, 0, 4),
        lambda: Pose(np.zeros((3, 3))),
        lambda: Pose(np.full((4, 4), np.nan)),
        lambda: Pose.from_quaternion([0, 0, 0], [0, 0, 0, 0]),
        lambda: backproject(np.ones((3, 3)), Intrinsics.from_hfov(4, 4, 90.0)),
    ],
)
def test_bad_geometry_raises_format_error(bad) -> None:
    with pytest.raises(FormatError):
        bad()


#: Matrices check_rigid refuses, and the words of the refusal: the readers' cases and more.
NOT_RIGID = {
    **READER_CASES,
    "projective": (np.vstack([np.eye(4)[:3], [0.0, 0.0, 0.1, 1.0]]), "last row"),
    "infinite": (with_rotation(np.full((3, 3), np.inf)), "finite"),
    "ragged": ([[1.0, 0.0], [0.0]], "4x4 matrix"),
}


@pytest.mark.parametrize("name", sorted(NOT_RIGID))
def test_check_rigid_refuses_what_is_not_a_rigid_transform(name: str) -> None:
    matrix, words = NOT_RIGID[name]
    with pytest.raises(FormatError, match=f"frame 3: .*{words}"):
        check_rigid(matrix, "frame 3")


@given(poses())
def test_check_rigid_accepts_rigid_transforms_unchanged(pose: Pose) -> None:
    checked = check_rigid(pose.matrix, "pose")
    assert np.array_equal(checked, pose.matrix) and checked.dtype == np.float64


def test_check_rigid_tolerance() -> None:
    nearly = with_rotation((1.0 + 4e-5) * np.eye(3))
    assert np.array_equal(check_rigid(nearly, "pose"), nearly)  # within the default 1e-4
    with pytest.raises(FormatError, match="not orthonormal"):
        check_rigid(nearly, "pose", tol=1e-5)


def test_normalised_quaternion_accepts_rounding_and_refuses_the_rest() -> None:
    q = normalised_quaternion([0.0, 0.0, 0.0, 1.0005], "pose")
    assert np.allclose(q, [0, 0, 0, 1], atol=0) and np.linalg.norm(q) == pytest.approx(1.0, abs=1e-15)
    for bad, words in (
        ([0, 0, 0, 1.5], "norm 1.5"),
        ([0, 0, 0, 0.9], "norm 0.9"),
        ([0, 0, np.nan, 1], "not a"),
        ([0, 0, 1], "not a"),
    ):
        with pytest.raises(FormatError, match=f"pose: .*{words}"):
            normalised_quaternion(bad, "pose")
