"""The embedded renderers: numpy ray caster checked analytically, MuJoCo checked against it."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from obsgraph.core import (
    BackendUnavailable,
    ConfigError,
    FormatError,
    Intrinsics,
    Pose,
    RenderError,
    backproject,
    camera_pose_from_yaw_pitch,
    config_from_dict,
    config_to_dict,
)
from obsgraph.envs.embedded import render_mujoco
from obsgraph.envs.embedded.render import BoxTable, RenderConfig, RenderedFrame, Renderer, make_renderer
from obsgraph.envs.embedded.render_numpy import NumpyBoxRenderer, face_shades
from obsgraph.envs.embedded.scene import SceneBox

FLOOR, CEILING, WEST, EAST, SOUTH, NORTH, TABLE, SOFA, CABINET, LAMP, CUP, RUG = range(1, 13)


def box(
    lo: tuple[float, float, float],
    hi: tuple[float, float, float],
    rgb: tuple[float, float, float],
    instance_id: int,
    emissive: bool = False,
) -> SceneBox:
    """A SceneBox from its corners."""
    center = tuple((a + b) / 2 for a, b in zip(lo, hi))
    half = tuple((b - a) / 2 for a, b in zip(lo, hi))
    return SceneBox(center, half, rgb, instance_id, emissive)  # type: ignore[arg-type]


def room_boxes() -> list[SceneBox]:
    """A 6 m x 5 m x 2.7 m room (interior x 0..6, y 0..5) with a doorway and some furniture: 20 boxes."""
    wall = (0.8, 0.78, 0.72)
    wood = (0.45, 0.3, 0.15)
    return [
        box((-0.1, -0.1, -0.1), (6.1, 5.1, 0.0), (0.55, 0.45, 0.35), FLOOR),
        box((-0.1, -0.1, 2.7), (6.1, 5.1, 2.8), (0.9, 0.9, 0.9), CEILING),
        box((-0.1, -0.1, 0.0), (0.0, 5.1, 2.7), wall, WEST),
        box((6.0, -0.1, 0.0), (6.1, 5.1, 2.7), (0.7, 0.75, 0.8), EAST),
        box((0.0, -0.1, 0.0), (2.5, 0.0, 2.7), wall, SOUTH),  # the south wall has a doorway, x 2.5..3.5
        box((3.5, -0.1, 0.0), (6.0, 0.0, 2.7), wall, SOUTH),
        box((2.5, -0.1, 2.1), (3.5, 0.0, 2.7), wall, SOUTH),
        box((0.0, 5.0, 0.0), (6.0, 5.1, 2.7), (0.75, 0.8, 0.7), NORTH),
        box((1.4, 2.6, 0.72), (2.6, 3.4, 0.76), wood, TABLE),
        box((1.45, 2.65, 0.0), (1.5, 2.7, 0.72), wood, TABLE),
        box((2.5, 2.65, 0.0), (2.55, 2.7, 0.72), wood, TABLE),
        box((1.45, 3.3, 0.0), (1.5, 3.35, 0.72), wood, TABLE),
        box((2.5, 3.3, 0.0), (2.55, 3.35, 0.72), wood, TABLE),
        box((4.2, 0.3, 0.0), (5.8, 1.2, 0.45), (0.2, 0.3, 0.6), SOFA),
        box((4.2, 0.3, 0.45), (5.8, 0.5, 0.9), (0.2, 0.3, 0.6), SOFA),
        box((5.5, 3.5, 0.0), (5.95, 4.5, 1.8), (0.6, 0.4, 0.3), CABINET),
        box((0.2, 4.4, 1.3), (0.6, 4.8, 1.6), (0.9, 0.85, 0.4), LAMP, emissive=True),
        box((0.37, 4.57, 0.0), (0.43, 4.63, 1.3), (0.3, 0.3, 0.3), LAMP),
        box((1.9, 2.9, 0.76), (2.0, 3.0, 0.86), (0.8, 0.1, 0.1), CUP),
        box((2.8, 1.0, 0.0), (4.0, 2.0, 0.01), (0.5, 0.1, 0.3), RUG),
    ]


def free_room_poses(count: int, seed: int) -> list[Pose]:
    """Camera poses 1.25 m high in the room, >= 0.3 m from furniture, pitch -14..+6 degrees."""
    rng = np.random.default_rng(seed)
    furniture = [b for b in room_boxes() if b.instance_id in (TABLE, SOFA, CABINET, LAMP)]
    poses = []
    while len(poses) < count:
        xy = rng.uniform([0.4, 0.4], [5.6, 4.6])
        if all(
            np.hypot(*np.maximum(np.maximum(np.array(b.min_corner[:2]) - xy, xy - np.array(b.max_corner[:2])), 0)) > 0.3
            for b in furniture
        ):
            yaw, pitch = rng.uniform(-math.pi, math.pi), math.radians(rng.uniform(-14.0, 6.0))
            poses.append(camera_pose_from_yaw_pitch([xy[0], xy[1], 1.25], yaw, pitch))
    return poses


@pytest.fixture(scope="module")
def room() -> list[SceneBox]:
    return room_boxes()


@pytest.fixture(scope="module")
def numpy_renderer(room: list[SceneBox]) -> NumpyBoxRenderer:
    return NumpyBoxRenderer(room)


# -- the numpy ray caster, against hand-computed expectations -----------------------------------


def test_numpy_facing_a_wall_gives_its_distance_and_id(numpy_renderer: NumpyBoxRenderer) -> None:
    # 1.5 m from the west wall's inner face (x = 0), looking at it (yaw = pi): a fronto-parallel
    # plane has the same z-depth at every pixel.
    pose = camera_pose_from_yaw_pitch([1.5, 2.5, 1.3], math.pi)
    frame = numpy_renderer.render(pose, Intrinsics.from_hfov(64, 48, 60.0))
    assert frame.depth[24, 32] == pytest.approx(1.5, abs=1e-6)
    assert frame.instance_ids[24, 32] == WEST
    wall = frame.instance_ids == WEST
    assert wall.mean() > 0.5
    np.testing.assert_allclose(frame.depth[wall], 1.5, atol=1e-6)


def test_numpy_box_edges_fall_on_hand_computed_pixels() -> None:
    # Camera at the origin looking along +x (yaw 0): camera x = -world y, camera y = -world z.
    # Box face at x = 2, y in [-0.5, 0.5], z in [-0.3, 0.3]: u = 100 X / 2 + 90 in [65, 115],
    # v = 80 Y / 2 + 75 in [63, 87]; a pixel is hit when its centre (k + 0.5) is inside.
    k = Intrinsics(fx=100.0, fy=80.0, cx=90.0, cy=75.0, width=200, height=150)
    with NumpyBoxRenderer([box((2.0, -0.5, -0.3), (3.0, 0.5, 0.3), (0.5, 0.5, 0.5), 7)]) as renderer:
        frame = renderer.render(camera_pose_from_yaw_pitch([0.0, 0.0, 0.0], 0.0), k)
    expected = np.zeros((150, 200), dtype=bool)
    expected[63:87, 65:115] = True
    np.testing.assert_array_equal(frame.instance_ids == 7, expected)
    np.testing.assert_array_equal(frame.instance_ids[~expected], 0)
    np.testing.assert_allclose(frame.depth[expected], 2.0, atol=1e-6)
    np.testing.assert_array_equal(frame.depth[~expected], 0.0)


def test_numpy_floor_straddling_the_camera_plane_has_ray_geometry_depth() -> None:
    # A floor that extends behind the camera: the ray through row v (pitch 0) drops by
    # y = (v + 0.5 - cy) / fy per metre of depth, so it meets z = 0 at depth 1.25 / y.
    k = Intrinsics.from_hfov(80, 60, 90.0)
    floor = box((-50.0, -50.0, -0.1), (50.0, 50.0, 0.0), (0.5, 0.5, 0.5), FLOOR)
    with NumpyBoxRenderer([floor], RenderConfig(far_m=30.0)) as renderer:
        frame = renderer.render(camera_pose_from_yaw_pitch([0.0, 0.0, 1.25], 0.3), k)
    y = (np.arange(60) + 0.5 - k.cy) / k.fy
    expected = np.where(y > 0, 1.25 / np.where(y > 0, y, 1.0), 0.0)
    expected = np.where(expected <= 30.0, expected, 0.0)
    np.testing.assert_allclose(frame.depth, np.repeat(expected[:, None], 80, axis=1), rtol=1e-6)
    np.testing.assert_array_equal(frame.instance_ids == FLOOR, np.repeat(expected[:, None] > 0, 80, axis=1))
    assert (frame.instance_ids[:30] == 0).all() and (frame.instance_ids[40:] == FLOOR).all()


def test_numpy_camera_inside_a_box_does_not_see_it() -> None:
    shell = box((-5.0, -5.0, -5.0), (5.0, 5.0, 5.0), (0.5, 0.5, 0.5), 1)
    inner = box((2.0, -0.5, -0.5), (2.5, 0.5, 0.5), (0.9, 0.1, 0.1), 2)
    with NumpyBoxRenderer([shell, inner]) as renderer:
        frame = renderer.render(camera_pose_from_yaw_pitch([0.0, 0.0, 0.0], 0.0), Intrinsics.from_hfov(40, 30, 90.0))
    assert set(np.unique(frame.instance_ids)) == {0, 2}
    np.testing.assert_allclose(frame.depth[frame.instance_ids == 2], 2.0, atol=1e-6)


def test_numpy_shading_follows_the_lighting_model() -> None:
    # Facing a wall whose normal is +x: headlight term 1, sun term 0 (sun disabled).
    config = RenderConfig(backend="numpy", ambient=0.2, headlight=0.5, sun=0.0)
    wall = box((-0.1, -3.0, 0.0), (0.0, 0.0, 3.0), (0.8, 0.6, 0.4), 1)
    glow = box((-0.1, 0.0, 0.0), (0.0, 3.0, 3.0), (0.5, 0.2, 0.1), 2, emissive=True)
    pose = camera_pose_from_yaw_pitch([2.0, 0.0, 1.5], math.pi)
    with make_renderer([wall, glow], config) as renderer:
        frame = renderer.render(pose, Intrinsics.from_hfov(40, 30, 90.0))
    np.testing.assert_allclose(face_shades(pose, config)[1], 0.7)
    # The camera looks along -x, so world +y (the glow box) is on the image's right.
    np.testing.assert_array_equal(frame.rgb[15, 5], [143, 107, 71])  # rint(255 * 0.7 * rgb)
    np.testing.assert_array_equal(frame.rgb[15, 35], [217, 87, 43])  # rint(255 * 1.7 * rgb)


def test_numpy_faces_of_one_box_differ_in_shade(numpy_renderer: NumpyBoxRenderer) -> None:
    # Looking down at the cabinet's corner from the room: its top, front and side faces.
    pose = camera_pose_from_yaw_pitch([4.0, 2.0, 2.4], math.atan2(2.0, 1.72), math.radians(-25.0))
    frame = numpy_renderer.render(pose, Intrinsics.from_hfov(160, 120, 90.0))
    colours = np.unique(frame.rgb[frame.instance_ids == CABINET].reshape(-1, 3), axis=0)
    assert len(colours) == 3


@settings(max_examples=40, deadline=None)
@given(
    center=st.tuples(*[st.floats(-5.0, 5.0)] * 3),
    half=st.tuples(*[st.floats(0.05, 2.0)] * 3),
    yaw=st.floats(-math.pi, math.pi),
    elevation=st.floats(-1.2, 1.2),
    distance=st.floats(1.2, 4.0),
)
def test_numpy_hits_lie_on_the_box_surface(
    center: tuple[float, float, float], half: tuple[float, float, float], yaw: float, elevation: float, distance: float
) -> None:
    c, h = np.array(center), np.array(half)
    ground = math.cos(elevation)
    direction = np.array([ground * math.cos(yaw), ground * math.sin(yaw), math.sin(elevation)])
    position = c - direction * distance * (np.linalg.norm(h) + 0.1)
    pose = camera_pose_from_yaw_pitch(position, yaw, elevation)
    k = Intrinsics(fx=30.0, fy=30.0, cx=16.5, cy=12.5, width=32, height=24)  # pixel (16, 12) looks at the centre
    with NumpyBoxRenderer([SceneBox(center, half, (0.5, 0.5, 0.5), 3)]) as renderer:
        frame = renderer.render(pose, k)
    assert frame.instance_ids[12, 16] == 3
    hit = frame.depth > 0
    np.testing.assert_array_equal(hit, frame.instance_ids == 3)
    points = pose.transform(backproject(frame.depth, k)[hit].astype(np.float64))
    offset = np.abs(points - c) - h  # <= 0 inside; 0 on the face the point lies on
    tolerance = 1e-5 * (1.0 + frame.depth[hit].max())
    assert (offset <= tolerance).all()
    assert (np.abs(offset.max(axis=1)) <= tolerance).all()


def test_numpy_is_deterministic(numpy_renderer: NumpyBoxRenderer) -> None:
    pose, k = free_room_poses(1, seed=3)[0], Intrinsics.from_hfov(96, 72, 90.0)
    first, second = numpy_renderer.render(pose, k), numpy_renderer.render(pose, k)
    for a, b in ((first.rgb, second.rgb), (first.depth, second.depth), (first.instance_ids, second.instance_ids)):
        np.testing.assert_array_equal(a, b)


# -- bad input and configuration --------------------------------------------------------------


def test_empty_box_list_renders_background() -> None:
    with make_renderer(iter([]), RenderConfig(backend="numpy")) as renderer:  # any iterable will do
        frame = renderer.render(Pose.identity(), Intrinsics.from_hfov(16, 12, 90.0))
    assert not frame.rgb.any() and not frame.depth.any() and not frame.instance_ids.any()
    assert frame.rgb.shape == (12, 16, 3) and frame.depth.dtype == np.float32 and frame.instance_ids.dtype == np.int32


@pytest.mark.parametrize("boxes", [None, "boxes", [1, 2], [box((0, 0, 0), (1, 1, 1), (0, 0, 0), 1), (1, 2)]])
def test_boxes_of_the_wrong_type_raise_format_error(boxes: object) -> None:
    with pytest.raises(FormatError, match="SceneBox"):
        make_renderer(boxes, RenderConfig(backend="numpy"))  # type: ignore[arg-type]


def test_bad_camera_arguments_raise_format_error(numpy_renderer: NumpyBoxRenderer) -> None:
    k = Intrinsics.from_hfov(16, 12, 90.0)
    with pytest.raises(FormatError, match="Pose"):
        numpy_renderer.render(np.eye(4), k)  # type: ignore[arg-type]
    with pytest.raises(FormatError, match="Intrinsics"):
        numpy_renderer.render(Pose.identity(), (16, 12))  # type: ignore[arg-type]
    with pytest.raises(FormatError, match="rigid"):
        numpy_renderer.render(Pose.from_rt(2.0 * np.eye(3), [0.0, 0.0, 0.0]), k)


def test_rendered_frame_checks_shapes_and_dtypes() -> None:
    rgb, depth, ids = np.zeros((4, 5, 3), np.uint8), np.zeros((4, 5), np.float32), np.zeros((4, 5), np.int32)
    assert RenderedFrame(rgb, depth, ids).valid_depth.shape == (4, 5)
    with pytest.raises(FormatError):
        RenderedFrame(rgb, depth.astype(np.float64), ids)  # type: ignore[arg-type]
    with pytest.raises(FormatError):
        RenderedFrame(rgb, depth, np.zeros((5, 4), np.int32))


def test_render_config_is_strict() -> None:
    config = RenderConfig(backend="numpy", far_m=20.0, sun_direction=(0.0, 0.0, -2.0))
    assert config_from_dict(RenderConfig, config_to_dict(config)) == config
    np.testing.assert_allclose(config.sun_direction_unit, [0.0, 0.0, -1.0])
    with pytest.raises(ConfigError):
        config_from_dict(RenderConfig, {"backend": "opengl"})
    with pytest.raises(ConfigError):
        config_from_dict(RenderConfig, {"fov": 90})
    for bad in ({"near_m": 0.0}, {"far_m": 0.01}, {"ambient": -0.1}, {"sun_direction": (0.0, 0.0, 0.0)}):
        with pytest.raises(ConfigError):
            RenderConfig(**bad)  # type: ignore[arg-type]
    with pytest.raises(ConfigError):
        make_renderer([], {"backend": "numpy"})  # type: ignore[arg-type]


def test_closed_renderer_raises(room: list[SceneBox]) -> None:
    renderer = NumpyBoxRenderer(room)
    renderer.close()
    renderer.close()
    with pytest.raises(RenderError, match="closed"):
        renderer.render(Pose.identity(), Intrinsics.from_hfov(16, 12, 90.0))


# -- backend choice ---------------------------------------------------------------------------


def _fail_with(error: Exception):  # noqa: ANN202 - a stand-in constructor
    def construct(*args: object, **kwargs: object) -> Renderer:
        raise error

    return construct


@pytest.mark.parametrize(
    ("error", "reason"),
    [
        (RenderError("no GL context in this test"), "no GL context in this test"),
        (BackendUnavailable("mujoco", "embedded"), r"obsgraph\[embedded\]"),
    ],
)
def test_auto_falls_back_to_numpy_with_a_warning(
    room: list[SceneBox], monkeypatch: pytest.MonkeyPatch, error: Exception, reason: str
) -> None:
    monkeypatch.setattr(render_mujoco, "MujocoBoxRenderer", _fail_with(error))
    with pytest.warns(RuntimeWarning, match=reason):
        renderer = make_renderer(iter(room), RenderConfig(backend="auto"))  # a one-shot iterator, read once
    assert isinstance(renderer, NumpyBoxRenderer) and isinstance(renderer, Renderer)
    frame = renderer.render(camera_pose_from_yaw_pitch([1.5, 2.5, 1.3], math.pi), Intrinsics.from_hfov(32, 24, 90.0))
    assert frame.instance_ids[12, 16] == WEST


def test_explicit_mujoco_backend_raises_instead_of_falling_back(
    room: list[SceneBox], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(render_mujoco, "MujocoBoxRenderer", _fail_with(RenderError("no GL context")))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(RenderError, match="no GL context"):
            make_renderer(room, RenderConfig(backend="mujoco"))


# -- MuJoCo, against the numpy oracle ---------------------------------------------------------


@pytest.fixture(scope="module")
def mujoco_renderer(room: list[SceneBox]):  # noqa: ANN201 - a generator fixture
    # Constructing the renderer (not pytest.importorskip) must be the first import of mujoco:
    # it sets MUJOCO_GL=egl first, and mujoco picks its GL platform when imported.
    try:
        renderer = render_mujoco.MujocoBoxRenderer(room, RenderConfig(backend="mujoco"))
    except BackendUnavailable as exc:
        pytest.skip(f"mujoco is not installed: {exc}")
    except RenderError as exc:
        pytest.skip(f"no GL context for MuJoCo: {exc}")
    yield renderer
    renderer.close()


def assert_frames_agree(mujoco_frame: RenderedFrame, numpy_frame: RenderedFrame) -> None:
    """>= 99.9 % equal ids and hit masks; median |depth difference| <= 1 mm where both hit."""
    assert mujoco_frame.depth.shape == numpy_frame.depth.shape
    assert np.mean(mujoco_frame.instance_ids == numpy_frame.instance_ids) >= 0.999
    assert np.mean(mujoco_frame.valid_depth == numpy_frame.valid_depth) >= 0.999
    both = mujoco_frame.valid_depth & numpy_frame.valid_depth
    if both.any():
        assert np.median(np.abs(mujoco_frame.depth[both] - numpy_frame.depth[both])) <= 1e-3


def test_mujoco_model_has_one_named_geom_per_box(
    mujoco_renderer: render_mujoco.MujocoBoxRenderer, room: list[SceneBox]
) -> None:
    import mujoco

    model = mujoco.MjModel.from_xml_string(render_mujoco.box_world_mjcf(BoxTable.from_boxes(room), RenderConfig()))
    assert model.ngeom == len(room)
    assert [model.geom(i).name for i in range(model.ngeom)] == [str(i) for i in range(len(room))]
    assert not model.geom_contype.any() and not model.geom_conaffinity.any()
    lamp = next(i for i, b in enumerate(room) if b.emissive)
    assert model.mat_emission[model.geom_matid[lamp]] == 1.0 and model.mat_emission[model.geom_matid[0]] == 0.0


def test_mujoco_matches_numpy_on_random_poses(
    mujoco_renderer: render_mujoco.MujocoBoxRenderer, numpy_renderer: NumpyBoxRenderer
) -> None:
    k = Intrinsics.from_hfov(160, 120, 90.0)
    for pose in free_room_poses(8, seed=0):
        assert_frames_agree(mujoco_renderer.render(pose, k), numpy_renderer.render(pose, k))


@pytest.mark.parametrize(
    "k",
    [
        Intrinsics(fx=110.0, fy=80.0, cx=70.0, cy=50.0, width=160, height=120),  # fx != fy, off-centre
        Intrinsics(fx=60.0, fy=75.0, cx=95.0, cy=66.0, width=160, height=120),
        Intrinsics.from_hfov(800, 600, 90.0),  # larger than the initial offscreen buffer
        Intrinsics.from_hfov(700, 200, 100.0),
        Intrinsics.from_hfov(48, 36, 70.0),  # and smaller again
    ],
)
def test_mujoco_matches_numpy_for_any_intrinsics_and_size(
    mujoco_renderer: render_mujoco.MujocoBoxRenderer, numpy_renderer: NumpyBoxRenderer, k: Intrinsics
) -> None:
    pose = free_room_poses(1, seed=5)[0]
    assert_frames_agree(mujoco_renderer.render(pose, k), numpy_renderer.render(pose, k))


def test_mujoco_sees_the_doorway_as_background_and_culls_a_box_around_the_camera(
    mujoco_renderer: render_mujoco.MujocoBoxRenderer, numpy_renderer: NumpyBoxRenderer
) -> None:
    k = Intrinsics.from_hfov(160, 120, 90.0)
    through_door = camera_pose_from_yaw_pitch([3.02, 1.53, 1.27], -math.pi / 2)
    inside_cabinet = camera_pose_from_yaw_pitch([5.7, 4.0, 1.25], math.pi)
    for pose in (through_door, inside_cabinet):
        mujoco_frame = mujoco_renderer.render(pose, k)
        assert_frames_agree(mujoco_frame, numpy_renderer.render(pose, k))
    assert mujoco_renderer.render(through_door, k).depth[60, 80] == 0.0
    assert CABINET not in mujoco_frame.instance_ids


def test_mujoco_rgb_resembles_numpy(
    mujoco_renderer: render_mujoco.MujocoBoxRenderer, numpy_renderer: NumpyBoxRenderer
) -> None:
    k = Intrinsics.from_hfov(160, 120, 90.0)
    for pose in free_room_poses(3, seed=1):
        difference = np.abs(mujoco_renderer.render(pose, k).rgb.astype(int) - numpy_renderer.render(pose, k).rgb)
        assert difference.mean() < 6.0


def test_mujoco_is_deterministic(mujoco_renderer: render_mujoco.MujocoBoxRenderer) -> None:
    pose, k = free_room_poses(1, seed=3)[0], Intrinsics.from_hfov(96, 72, 90.0)
    first, second = mujoco_renderer.render(pose, k), mujoco_renderer.render(pose, k)
    for a, b in ((first.rgb, second.rgb), (first.depth, second.depth), (first.instance_ids, second.instance_ids)):
        np.testing.assert_array_equal(a, b)


def test_mujoco_renderers_coexist_and_close(mujoco_renderer: render_mujoco.MujocoBoxRenderer) -> None:
    k = Intrinsics.from_hfov(32, 24, 90.0)
    pose = camera_pose_from_yaw_pitch([1.5, 2.5, 1.3], math.pi)
    with render_mujoco.MujocoBoxRenderer([], RenderConfig(backend="mujoco")) as empty:
        frame = empty.render(pose, k)
        assert not frame.rgb.any() and not frame.depth.any() and not frame.instance_ids.any()
        assert mujoco_renderer.render(pose, k).instance_ids[12, 16] == WEST
    with pytest.raises(RenderError, match="closed"):
        empty.render(pose, k)
    empty.close()


@pytest.mark.parametrize("seed", [0, 5])
def test_mujoco_matches_numpy_in_generated_houses(seed: int) -> None:
    """The same rig views of a generated house agree: ids on >= 99.9 % of pixels, depth to 1 mm."""
    from obsgraph.envs.embedded.env import EmbeddedEnv, EmbeddedEnvConfig, RigConfig
    from obsgraph.envs.embedded.house import generate_house

    house = generate_house(seed)
    try:
        gl = render_mujoco.MujocoBoxRenderer(house.boxes())
    except (BackendUnavailable, RenderError) as exc:
        pytest.skip(f"no MuJoCo GL context: {exc}")
    config = EmbeddedEnvConfig(rig=RigConfig(width=160, height=120), render=RenderConfig(backend="numpy"))
    with gl, EmbeddedEnv(house, config) as env:
        for room in house.rooms[:4]:
            xy = env.nav.snap_to_largest_component(np.asarray(room.polygon_xy).mean(axis=0))
            for yaw in np.linspace(0.0, 2.0 * np.pi, 3, endpoint=False):
                pose = env.camera_pose(xy, float(yaw))
                assert_frames_agree(gl.render(pose, config.rig.intrinsics), env.render_pose(pose))


def test_mujoco_matches_numpy_in_a_dense_house() -> None:
    """A crowded dense house (thousands of boxes, small things on shelves) renders alike in both."""
    from obsgraph.envs.embedded.env import EmbeddedEnv, EmbeddedEnvConfig, RigConfig
    from obsgraph.envs.embedded.house import HouseConfig, generate_house

    house = generate_house(3000, HouseConfig.hm3d())
    try:
        gl = render_mujoco.MujocoBoxRenderer(house.boxes())
    except (BackendUnavailable, RenderError) as exc:
        pytest.skip(f"no MuJoCo GL context: {exc}")
    config = EmbeddedEnvConfig(rig=RigConfig(width=160, height=120), render=RenderConfig(backend="numpy"))
    with gl, EmbeddedEnv(house, config) as env:
        for room in house.rooms[:3]:
            xy = env.nav.snap_to_largest_component(np.asarray(room.interior_point_xy))
            for yaw in np.linspace(0.0, 2.0 * np.pi, 2, endpoint=False):
                pose = env.camera_pose(xy, float(yaw))
                assert_frames_agree(gl.render(pose, config.rig.intrinsics), env.render_pose(pose))
