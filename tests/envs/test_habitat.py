"""The Habitat adapter against a small fake ``habitat_sim`` (tests/envs/fake_habitat_sim/, imported
by the ``fake_habitat_sim`` fixture of tests/envs/conftest.py), on its floor scenes.

The fake renders an infinite floor at the navmesh height in Habitat's conventions (y up, OpenGL
cameras) and navigates over rectangles, so the expectations below are computed by hand in our
z-up world: the rig's camera 1.5 m above the floor, tilted 30° down, the floor back-projecting
onto z = floor height, moves of at most 1 m along the path.
"""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Iterator
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from obsgraph.core import (
    BackendUnavailable,
    ConfigError,
    FormatError,
    MoveTo,
    NavigationError,
    Pose,
    RenderError,
    Stop,
    TargetNotNavigable,
    TargetUnreachable,
    backproject,
    camera_pose_from_yaw_pitch,
    config_from_dict,
    config_to_dict,
)
from obsgraph.envs import Environment
from obsgraph.envs.embedded.env import RigConfig
from obsgraph.envs.habitat import (
    HabitatConfig,
    HabitatEnv,
    base_pose_from_habitat,
    get_hm3d_scene_paths,
    habitat_from_world,
    habitat_rotation_from_yaw,
    resolve_hm3d_split,
    world_from_habitat,
    yaw_from_habitat_rotation,
)

SCENE_ID = "00800-TEEsavR23oF"
FLOOR_Y = 0.25
#: Odd sizes put a pixel centre on the optical axis: (32, 24) at cx = 32.5, cy = 24.5.
RIG = RigConfig(width=65, height=49)
#: Habitat x-z rectangles: corridor A, arm B overlapping A in x [4, 4.5], island C. In our world
#: (y = -z): A is x [0, 4.5] y [0, 2], B is x [4, 6] y [0, 8], C is x [10, 12] y [0, 2].
NAVMESH = {"floor_y": FLOOR_Y, "rectangles": [[0.0, -2.0, 4.5, 0.0], [4.0, -8.0, 6.0, 0.0], [10.0, -2.0, 12.0, 0.0]]}
#: Semantic patches (habitat x0, z0, x1, z1, id), first match wins: a rug (id 2) at our x [0, 3],
#: y [0, 3]; an unannotated id 9 at x >= 3; the floor (id 1) elsewhere.
SCENE = {"floor_y": FLOOR_Y, "patches": [[0, -3, 3, 0, 2], [3, -100, 100, 100, 9], [-100, -100, 100, 100, 1]]}
SEMANTIC_TXT = 'HM3D Semantic Annotations\n1,AABBCC,"floor",0\n2,DDEEFF,"rug",0\n'


def _write_scene(root: Path, semantic: bool = True) -> Path:
    folder = root / "val" / SCENE_ID
    folder.mkdir(parents=True)
    (folder / "TEEsavR23oF.basis.glb").write_text(json.dumps(SCENE))
    (folder / "TEEsavR23oF.basis.navmesh").write_text(json.dumps(NAVMESH))
    if semantic:
        (folder / "TEEsavR23oF.semantic.glb").write_text("")
        (folder / "TEEsavR23oF.semantic.txt").write_text(SEMANTIC_TXT)
    (root / "hm3d_annotated_basis.scene_dataset_config.json").write_text("{}")
    return root


@pytest.fixture
def hm3d_root(tmp_path: Path) -> Path:
    return _write_scene(tmp_path / "hm3d")


@pytest.fixture
def env(fake_habitat_sim: ModuleType, hm3d_root: Path) -> Iterator[HabitatEnv]:
    with HabitatEnv(HabitatConfig(str(hm3d_root), SCENE_ID, rig=RIG)) as habitat_env:
        yield habitat_env


def _start(x: float, y: float, yaw: float) -> Pose:
    c, s = math.cos(yaw), math.sin(yaw)
    return Pose.from_rt([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]], [x, y, FLOOR_Y])


def _angle_deg(a: float) -> float:
    return (math.degrees(a) + 180.0) % 360.0 - 180.0


# -- conversions ------------------------------------------------------------------------------
def test_points_map_between_habitat_and_our_world() -> None:
    np.testing.assert_allclose(habitat_from_world([1.0, 2.0, 3.0]), [1.0, 3.0, -2.0])
    np.testing.assert_allclose(world_from_habitat([1.0, 3.0, -2.0]), [1.0, 2.0, 3.0])
    points = np.arange(12.0).reshape(2, 2, 3)
    np.testing.assert_allclose(world_from_habitat(habitat_from_world(points)), points)
    with pytest.raises(FormatError):
        habitat_from_world([1.0, 2.0])


def test_yaw_of_habitat_agent_rotations_by_hand() -> None:
    s = math.sqrt(0.5)
    assert yaw_from_habitat_rotation([0.0, 0.0, 0.0, 1.0]) == pytest.approx(math.pi / 2)  # looks along -z: our +y
    assert abs(yaw_from_habitat_rotation([0.0, s, 0.0, s])) == pytest.approx(math.pi)  # +90° about y: along -x
    assert yaw_from_habitat_rotation([0.0, -s, 0.0, s]) == pytest.approx(0.0, abs=1e-12)  # -90°: along +x
    tilted = [math.sin(-0.25), 0.0, 0.0, math.cos(-0.25)]  # looking down 0.5 rad keeps the heading
    assert yaw_from_habitat_rotation(tilted) == pytest.approx(math.pi / 2)
    with pytest.raises(FormatError):
        yaw_from_habitat_rotation([math.sin(math.pi / 4), 0.0, 0.0, math.cos(math.pi / 4)])  # straight up
    with pytest.raises(FormatError):
        yaw_from_habitat_rotation([0.0, 0.0, 0.0])


@settings(max_examples=50, deadline=None)
@given(st.floats(-math.pi + 1e-6, math.pi))
def test_habitat_rotation_from_yaw_round_trips(yaw: float) -> None:
    quat = habitat_rotation_from_yaw(yaw)
    assert quat[0] == pytest.approx(0.0, abs=1e-12) and quat[2] == pytest.approx(0.0, abs=1e-12)  # about y only
    assert _angle_deg(yaw_from_habitat_rotation(quat) - yaw) == pytest.approx(0.0, abs=1e-6)


def test_base_pose_from_a_habitat_agent_state() -> None:
    s = math.sqrt(0.5)
    pose = base_pose_from_habitat([1.0, 0.3, -2.0], [0.0, s, 0.0, s])
    np.testing.assert_allclose(pose.translation, [1.0, 2.0, 0.3])
    np.testing.assert_allclose(pose.rotation, [[-1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 1.0]], atol=1e-12)


# -- configuration and scene files ------------------------------------------------------------
def test_split_follows_the_3dmem_rule() -> None:
    assert resolve_hm3d_split("00799-abc") == "train"
    assert resolve_hm3d_split("00800-TEEsavR23oF") == "val"
    assert resolve_hm3d_split("00100-abc", "val") == "val"
    with pytest.raises(ConfigError):
        resolve_hm3d_split("TEEsavR23oF")


def test_scene_paths_and_missing_files(tmp_path: Path) -> None:
    root = _write_scene(tmp_path / "hm3d", semantic=False)
    paths = get_hm3d_scene_paths(root, SCENE_ID)
    assert paths.scene_glb == root / "val" / SCENE_ID / "TEEsavR23oF.basis.glb"
    assert paths.navmesh.name == "TEEsavR23oF.basis.navmesh" and not paths.has_semantics
    paths.navmesh.unlink()
    with pytest.raises(FormatError, match=r"TEEsavR23oF\.basis\.navmesh"):
        get_hm3d_scene_paths(root, SCENE_ID)
    with pytest.raises(FormatError, match="missing"):
        get_hm3d_scene_paths(root, SCENE_ID, "train")


def test_config_is_strict_and_round_trips() -> None:
    config = config_from_dict(
        HabitatConfig,
        {"scene_dataset_root": "/hm3d", "scene_id": SCENE_ID, "rig": {"width": 64, "height": 48}, "semantic": False},
    )
    assert (config.rig.width, config.rig.hfov_deg, config.rig.tilt_deg) == (64, 120.0, -30.0)
    assert config_from_dict(HabitatConfig, config_to_dict(config)) == config
    assert config.scene_dataset_config_path == Path("/hm3d/hm3d_annotated_basis.scene_dataset_config.json")
    assert HabitatConfig("/hm3d", SCENE_ID).rig == RigConfig.threedmem()
    for bad in (
        {"scene_id": "TEEsavR23oF"},
        {"step_length_m": 0.0},
        {"split": "test"},
        {"semantic": "yes"},
        {"gpu_device_id": -2},
        {"unknown": 1},
    ):
        with pytest.raises(ConfigError):
            config_from_dict(HabitatConfig, {"scene_dataset_root": "/hm3d", "scene_id": SCENE_ID, **bad})


def test_missing_habitat_sim_names_the_install(monkeypatch: pytest.MonkeyPatch, hm3d_root: Path) -> None:
    monkeypatch.setitem(sys.modules, "habitat_sim", None)
    with pytest.raises(BackendUnavailable) as info:
        HabitatEnv(HabitatConfig(str(hm3d_root), SCENE_ID, rig=RIG))
    assert info.value.backend == "habitat_sim" and isinstance(info.value, ImportError)
    message = str(info.value)
    assert "conda install habitat-sim" in message and "-c aihabitat" in message and "not on PyPI" in message


def test_missing_dataset_config_or_semantics(fake_habitat_sim: ModuleType, tmp_path: Path) -> None:
    root = _write_scene(tmp_path / "hm3d", semantic=False)
    with pytest.raises(FormatError, match="semantic"):
        HabitatEnv(HabitatConfig(str(root), SCENE_ID, rig=RIG, semantic=True))
    with pytest.raises(FormatError, match="scene dataset config"):
        HabitatEnv(HabitatConfig(str(root), SCENE_ID, rig=RIG, scene_dataset_config=str(tmp_path / "nope.json")))


def test_broken_scene_files_raise_typed_errors(fake_habitat_sim: ModuleType, tmp_path: Path) -> None:
    root = _write_scene(tmp_path / "hm3d", semantic=False)
    folder = root / "val" / SCENE_ID
    (folder / "TEEsavR23oF.basis.navmesh").write_text("not a navmesh")
    with pytest.raises(FormatError, match="could not load the navmesh"):
        HabitatEnv(HabitatConfig(str(root), SCENE_ID, rig=RIG))
    (folder / "TEEsavR23oF.basis.glb").write_text("not a scene")
    with pytest.raises(RenderError, match="gpu_device_id=-1"):
        HabitatEnv(HabitatConfig(str(root), SCENE_ID, rig=RIG))


# -- the simulator set-up -----------------------------------------------------------------------
def test_simulator_is_configured_like_3dmem(env: HabitatEnv, hm3d_root: Path) -> None:
    assert isinstance(env, Environment)
    config = env.simulator.config
    assert config.sim_cfg.scene_id == str(hm3d_root / "val" / SCENE_ID / "TEEsavR23oF.basis.glb")
    assert config.sim_cfg.scene_dataset_config_file == str(hm3d_root / "hm3d_annotated_basis.scene_dataset_config.json")
    assert config.sim_cfg.gpu_device_id == 0 and config.sim_cfg.load_semantic_mesh
    specs = config.agents[0].sensor_specifications
    assert [s.uuid for s in specs] == ["color_sensor", "depth_sensor", "semantic_sensor"]
    for spec in specs:
        assert list(spec.resolution) == [49, 65] and spec.hfov == 120.0
        np.testing.assert_allclose(spec.position, [0.0, 1.5, 0.0])
        np.testing.assert_allclose(spec.orientation, [math.radians(-30.0), 0.0, 0.0])
    assert env.has_semantic_sensor


# -- observations --------------------------------------------------------------------------------
def test_reset_takes_seven_views_with_the_rig_geometry(env: HabitatEnv) -> None:
    observations = env.reset(_start(1.0, 1.0, 0.5))
    assert len(observations) == 7
    assert [o.frame_index for o in observations] == list(range(7))
    offsets_deg = [_angle_deg(o.world_T_cam.yaw - 0.5) for o in observations]
    assert sorted(offsets_deg) == pytest.approx([-120.0, -80.0, -40.0, 0.0, 40.0, 80.0, 120.0], abs=1e-6)
    assert offsets_deg[-1] == pytest.approx(0.0, abs=1e-9)  # forward view last
    for obs, offset in zip(observations, offsets_deg):
        assert obs.intrinsics == RIG.intrinsics and obs.intrinsics.fx == obs.intrinsics.fy
        assert obs.intrinsics.fx == pytest.approx(32.5 / math.tan(math.radians(60.0)))
        yaw = 0.5 + math.radians(offset)
        expected = camera_pose_from_yaw_pitch([1.0, 1.0, FLOOR_Y + 1.5], yaw, math.radians(-30.0))
        assert obs.world_T_cam.is_close(expected, atol=1e-6), (obs.world_T_cam, expected)
        assert obs.rgb.shape == (49, 65, 3) and obs.rgb.dtype == np.uint8
    heading = yaw_from_habitat_rotation(_xyzw(env.simulator.get_agent(0).get_state().rotation))
    assert heading == pytest.approx(0.5)  # the agent ends facing its heading


def _xyzw(q: object) -> list[float]:
    return [q.x, q.y, q.z, q.w]  # type: ignore[attr-defined]


def test_floor_depth_back_projects_onto_the_floor(env: HabitatEnv) -> None:
    for obs in env.reset(_start(1.0, 1.0, 0.5)):
        # The optical axis leaves 1.5 m above the floor 30° down: it meets the floor 1.5 / sin 30° = 3 m on.
        assert obs.depth[24, 32] == pytest.approx(3.0, rel=1e-5)
        valid = obs.valid_depth
        assert 0.3 < valid.mean() < 1.0 and not valid[0].any()  # the top rows look above the horizon
        world = obs.world_T_cam.transform(backproject(obs.depth, obs.intrinsics)[valid])
        np.testing.assert_allclose(world[:, 2], FLOOR_Y, atol=1e-4)


def test_semantic_ids_become_labelled_instance_ids(env: HabitatEnv) -> None:
    assert env.instance_labels() == {1: "floor", 2: "rug"}
    seen: set[int] = set()
    for obs in env.reset(_start(1.0, 1.0, 0.5)):
        assert obs.instance_ids is not None and obs.instance_ids.dtype == np.int32
        valid = obs.valid_depth
        world = obs.world_T_cam.transform(backproject(obs.depth, obs.intrinsics)[valid])
        x, y = world[:, 0], world[:, 1]
        in_rug = (x >= 0) & (x <= 3) & (y >= 0) & (y <= 3)
        expected = np.where(in_rug, 2, np.where(x >= 3, 0, 1))  # id 9 is not annotated: 0
        clear = np.minimum.reduce([np.abs(x), np.abs(x - 3), np.abs(y), np.abs(y - 3)]) > 1e-3
        np.testing.assert_array_equal(obs.instance_ids[valid][clear], expected[clear])
        assert not obs.instance_ids[~valid].any()
        seen |= set(np.unique(obs.instance_ids).tolist())
    assert seen == {0, 1, 2}


def test_scene_without_semantics_has_no_instance_ids(fake_habitat_sim: ModuleType, tmp_path: Path) -> None:
    root = _write_scene(tmp_path / "hm3d", semantic=False)
    with HabitatEnv(HabitatConfig(str(root), SCENE_ID, rig=RIG)) as plain:
        assert not plain.has_semantic_sensor and plain.instance_labels() == {}
        specs = plain.simulator.config.agents[0].sensor_specifications
        assert [s.uuid for s in specs] == ["color_sensor", "depth_sensor"]
        assert all(o.instance_ids is None for o in plain.reset(_start(1.0, 1.0, 0.0)))


def test_reset_accepts_a_camera_pose_and_snaps_the_start(env: HabitatEnv) -> None:
    camera = camera_pose_from_yaw_pitch([1.0, 2.2, FLOOR_Y + 1.5], -0.7, math.radians(-30.0))
    env.reset(camera)
    np.testing.assert_allclose(env.agent_pose.translation, [1.0, 2.0, FLOOR_Y], atol=1e-6)  # snapped onto A
    assert env.heading == pytest.approx(-0.7)
    with pytest.raises(TargetNotNavigable):
        env.reset(_start(1.0, 3.0, 0.0))


def test_default_start_is_seeded_and_navigable(fake_habitat_sim: ModuleType, hm3d_root: Path) -> None:
    starts = []
    for _ in range(2):
        with HabitatEnv(HabitatConfig(str(hm3d_root), SCENE_ID, rig=RIG, seed=3)) as seeded:
            seeded.reset()
            starts.append(seeded.agent_pose.translation)
            assert seeded.is_navigable(seeded.position_xy) and seeded.heading == 0.0
    np.testing.assert_array_equal(starts[0], starts[1])
    assert starts[0][2] == pytest.approx(FLOOR_Y)


# -- moves --------------------------------------------------------------------------------------
def test_move_walks_at_most_one_metre_along_the_path(env: HabitatEnv) -> None:
    env.reset(_start(3.65, 1.0, 0.0))
    # The path turns at the centre of A ∩ B, (4.25, 1.0): 0.6 m along +x, then 5 m along +y.
    result = env.step(MoveTo(4.25, 6.0))
    assert result.path_length_m == pytest.approx(1.0)
    np.testing.assert_allclose(result.agent_pose.translation, [4.25, 1.4, FLOOR_Y], atol=1e-5)
    assert env.heading == pytest.approx(math.atan2(0.4, 0.6))  # the direction walked
    assert len(result.observations) == 3 and [o.frame_index for o in result.observations] == [7, 8, 9]
    assert result.observations[-1].world_T_cam.yaw == pytest.approx(env.heading)
    assert all(o.time_s == 1.0 for o in result.observations) and not result.done

    result = env.step(MoveTo(4.25, 1.7, yaw=1.0))
    assert result.path_length_m == pytest.approx(0.3)
    assert env.path_length_m == pytest.approx(1.3) and env.step_count == 2
    np.testing.assert_allclose(env.position_xy, [4.25, 1.7], atol=1e-5)
    assert env.heading == 1.0 and result.observations[-1].world_T_cam.yaw == pytest.approx(1.0)
    assert env.geodesic_distance(np.array([3.65, 1.0]), np.array([4.25, 6.0])) == pytest.approx(5.6, abs=1e-5)


def test_targets_slightly_off_the_navmesh_are_snapped(env: HabitatEnv) -> None:
    env.reset(_start(1.0, 1.0, 0.0))
    result = env.step(MoveTo(1.0, 2.3))
    assert result.path_length_m == pytest.approx(1.0)
    np.testing.assert_allclose(env.position_xy, [1.0, 2.0], atol=1e-5)


@pytest.mark.parametrize("target", [(1.0, 3.0), (1.0, 10.0)])
def test_targets_off_the_navmesh_are_not_navigable(env: HabitatEnv, target: tuple[float, float]) -> None:
    env.reset(_start(1.0, 1.0, 0.0))
    with pytest.raises(TargetNotNavigable, match="navmesh"):
        env.step(MoveTo(*target))
    assert env.path_length_m == 0.0 and env.agent_pose.is_close(_start(1.0, 1.0, 0.0))


def test_targets_on_another_island_are_unreachable(env: HabitatEnv) -> None:
    env.reset(_start(1.0, 1.0, 0.0))
    with pytest.raises(TargetUnreachable):
        env.step(MoveTo(11.0, 1.0))
    assert env.geodesic_distance(np.array([1.0, 1.0]), np.array([11.0, 1.0])) == math.inf


def test_path_finder_bounds_are_the_rectangles_extent(env: HabitatEnv) -> None:
    lower, upper = env.simulator.pathfinder.get_bounds()
    assert lower.dtype == upper.dtype == np.float32 and lower.shape == upper.shape == (3,)
    np.testing.assert_allclose(lower, [0.0, FLOOR_Y, -8.0])  # habitat x-z: A, B and C span x [0, 12], z [-8, 0]
    np.testing.assert_allclose(upper, [12.0, FLOOR_Y, 0.0])


def test_navigability_queries_keep_the_input_shape(env: HabitatEnv) -> None:
    env.reset(_start(1.0, 1.0, 0.0))
    xy = np.array([[[1.0, 1.0], [1.0, 3.0]], [[11.0, 1.0], [np.nan, 1.0]]])
    np.testing.assert_array_equal(env.is_navigable(xy), [[True, False], [True, False]])
    with pytest.raises(FormatError):
        env.is_navigable(np.zeros(3))
    with pytest.raises(FormatError):
        env.geodesic_distance(np.array([1.0, np.nan]), np.array([1.0, 1.0]))


def test_stop_ends_the_episode_and_close_closes_the_simulator(env: HabitatEnv) -> None:
    with pytest.raises(NavigationError, match="reset"):
        env.step(MoveTo(1.0, 1.0))
    env.reset(_start(1.0, 1.0, 0.0))
    result = env.step(Stop(answer="the rug"))
    assert result.done and result.observations == () and result.path_length_m == 0.0
    with pytest.raises(NavigationError, match="ended"):
        env.step(MoveTo(2.0, 1.0))
    assert len(env.reset(_start(1.0, 1.0, 0.0))) == 7  # a new episode
    env.close()
    env.close()
    assert env.simulator.closed
    with pytest.raises(NavigationError, match="closed"):
        env.reset(_start(1.0, 1.0, 0.0))
