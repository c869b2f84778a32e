"""The fake ``habitat_sim`` as a stand-in: :class:`HabitatEnv` over an embedded-house scene.

``habitat_sim.standin.write_embedded_scene`` writes one of our generated houses in HM3D's layout;
the fake renders it with our renderer and navigates its nav grid, so :class:`HabitatEnv` there must
see and walk what :class:`EmbeddedEnv` sees and walks in the same house (the conversions between
Habitat's y-up, OpenGL-camera world and ours being the adapter's).
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Iterator
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from obsgraph.core import ConfigError, FormatError, MoveTo, Pose, RenderError, base_pose, camera_pose_from_yaw_pitch
from obsgraph.envs.embedded.env import EmbeddedEnv, EmbeddedEnvConfig, RigConfig
from obsgraph.envs.embedded.house import House, HouseConfig, generate_house
from obsgraph.envs.embedded.navigation import NavGrid
from obsgraph.envs.embedded.render import RenderConfig, make_renderer
from obsgraph.envs.habitat import (
    HM3D_SCENE_DATASET_CONFIG_NAME,
    HabitatConfig,
    HabitatEnv,
    get_hm3d_scene_paths,
    habitat_from_world,
    world_from_habitat,
)
from obsgraph.envs.recorded.openeqa import CV_R_GL, WORLD_R_HABITAT

SCENE_ID = "00800-TEEsavR23oF"
SEED, N_ROOMS = 3, 3
RIG = RigConfig(width=64, height=48)
CELL_M = EmbeddedEnvConfig().navigation.cell_size_m


@pytest.fixture(scope="module")
def house() -> House:
    return generate_house(SEED, HouseConfig(n_rooms=N_ROOMS))


@pytest.fixture(scope="module")
def nav(house: House) -> NavGrid:
    return NavGrid.from_footprints(house.obstacle_footprints(), house.bounds_xy, EmbeddedEnvConfig().navigation)


@pytest.fixture
def standin(fake_habitat_sim: ModuleType) -> ModuleType:
    import habitat_sim.standin

    return habitat_sim.standin


@pytest.fixture
def root(standin: ModuleType, tmp_path: Path) -> Path:
    return standin.write_embedded_scene(tmp_path / "hm3d", SCENE_ID, SEED, n_rooms=N_ROOMS)


@pytest.fixture
def env(root: Path) -> Iterator[HabitatEnv]:
    with HabitatEnv(HabitatConfig(str(root), SCENE_ID, rig=RIG)) as habitat_env:
        yield habitat_env


@pytest.fixture
def embedded(house: House) -> Iterator[EmbeddedEnv]:
    with EmbeddedEnv(house, EmbeddedEnvConfig(rig=RIG, render=RenderConfig(backend="numpy"))) as embedded_env:
        yield embedded_env


def _start(embedded: EmbeddedEnv, yaw: float = 0.7) -> Pose:
    """A navigable start in the nav grid's largest region: the embedded env's own, turned to ``yaw``."""
    return base_pose(embedded.default_start().translation[:2], yaw)


def _habitat_pose(world_T_cam: Pose) -> tuple[np.ndarray, np.ndarray]:
    """The Habitat position and rotation ``[x, y, z, w]`` of a camera (OpenGL axes) at our ``world_T_cam``."""
    habitat_T_glcam = WORLD_R_HABITAT.T @ world_T_cam.rotation @ CV_R_GL
    return world_T_cam.translation @ WORLD_R_HABITAT, Rotation.from_matrix(habitat_T_glcam).as_quat()


def _small_region_point(nav: NavGrid) -> np.ndarray:
    """The centre of a free cell outside the grid's largest connected region."""
    cells = np.argwhere(nav.free_mask & ~nav.largest_component_mask)
    assert len(cells), "the test house should have a free cell cut off from the largest region"
    return nav.cell_to_world(cells[0])


# -- the scene writer -------------------------------------------------------------------------
def test_write_embedded_scene_lays_out_an_hm3d_scene(standin: ModuleType, house: House, tmp_path: Path) -> None:
    root = standin.write_embedded_scene(tmp_path / "hm3d", SCENE_ID, SEED, n_rooms=N_ROOMS, object_density=1.0)
    assert root == tmp_path / "hm3d"
    paths = get_hm3d_scene_paths(root, SCENE_ID)
    assert paths.has_semantics and (root / HM3D_SCENE_DATASET_CONFIG_NAME).is_file()
    json.loads((root / HM3D_SCENE_DATASET_CONFIG_NAME).read_text())
    settings = {"embedded_house": {"seed": SEED, "n_rooms": N_ROOMS, "object_density": 1.0, "renderer": "numpy"}}
    for path in (paths.scene_glb, paths.navmesh, paths.semantic_glb):
        assert json.loads(path.read_text()) == settings
    header, *rows = paths.semantic_txt.read_text().splitlines()
    assert header == "HM3D Semantic Annotations"
    parsed = {}
    for row in rows:
        match = re.fullmatch(r'(\d+),([0-9A-F]{6}),"([^"]+)",(-?\d+)', row)
        assert match is not None, row
        parsed[int(match.group(1))] = match.group(3)
    assert parsed == dict(house.instance_labels)
    assert len({row.split(",")[1] for row in rows}) == len(rows)  # one colour per id

    standin.write_embedded_scene(tmp_path / "other", "00012-abc", 5, n_rooms=4, renderer="auto", split="auto")
    assert json.loads(get_hm3d_scene_paths(tmp_path / "other", "00012-abc").scene_glb.read_text()) == {
        "embedded_house": {"seed": 5, "n_rooms": 4, "object_density": 1.0, "renderer": "auto"}
    }
    assert (tmp_path / "other" / "train" / "00012-abc" / "abc.basis.navmesh").is_file()
    with pytest.raises(ConfigError):
        standin.write_embedded_scene(tmp_path / "bad", "TEEsavR23oF", SEED)
    with pytest.raises(ValueError, match="renderer"):
        standin.write_embedded_scene(tmp_path / "bad", SCENE_ID, SEED, renderer="opengl")


def test_malformed_embedded_scenes_raise_typed_errors(root: Path) -> None:
    paths = get_hm3d_scene_paths(root, SCENE_ID)
    paths.navmesh.write_text(json.dumps({"embedded_house": {"seed": SEED, "rooms": 3}}))
    with pytest.raises(FormatError, match="could not load the navmesh"):
        HabitatEnv(HabitatConfig(str(root), SCENE_ID, rig=RIG))
    paths.scene_glb.write_text(json.dumps({"embedded_house": {"seed": -1}}))
    with pytest.raises(RenderError, match="seed"):
        HabitatEnv(HabitatConfig(str(root), SCENE_ID, rig=RIG))


# -- observations -------------------------------------------------------------------------------
def test_reset_frames_agree_with_the_embedded_env(env: HabitatEnv, embedded: EmbeddedEnv) -> None:
    start = _start(embedded)
    habitat_frames, embedded_frames = env.reset(start), embedded.reset(start)
    assert len(habitat_frames) == len(embedded_frames) == 7
    for ours, theirs in zip(habitat_frames, embedded_frames):
        np.testing.assert_allclose(ours.world_T_cam.matrix, theirs.world_T_cam.matrix, atol=1e-5)
        assert ours.intrinsics == theirs.intrinsics == RIG.intrinsics
        assert ours.rgb.shape == (48, 64, 3) and ours.depth.dtype == np.float32
        assert ours.valid_depth.mean() > 0.95  # the walls, floor and ceiling close the house
        np.testing.assert_allclose(ours.depth, theirs.depth, atol=1e-4)
        assert ours.instance_ids is not None and theirs.instance_ids is not None
        assert (ours.instance_ids == theirs.instance_ids).mean() >= 0.99
        assert len(np.unique(ours.instance_ids)) >= 3
        close_rgb = np.abs(ours.rgb.astype(int) - theirs.rgb.astype(int)).max(axis=-1) <= 2
        assert close_rgb.mean() >= 0.99
    assert len({o.rgb.tobytes() for o in habitat_frames}) == 7  # seven different views


def test_sensors_share_one_renderer_and_one_frame_per_pose(
    standin: ModuleType, root: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    standin._house.cache_clear()
    standin._nav_grid.cache_clear()
    generated, made, rendered = [], [], []
    real_generate, real_make = standin.generate_house, standin.make_renderer

    def counting_generate(*args: object, **kwargs: object) -> House:
        generated.append(args)
        return real_generate(*args, **kwargs)

    def counting_make(*args: object, **kwargs: object) -> object:
        renderer = real_make(*args, **kwargs)
        real_render = renderer.render
        monkeypatch.setattr(renderer, "render", lambda *a: rendered.append(a) or real_render(*a))
        made.append(renderer)
        return renderer

    monkeypatch.setattr(standin, "generate_house", counting_generate)
    monkeypatch.setattr(standin, "make_renderer", counting_make)
    with HabitatEnv(HabitatConfig(str(root), SCENE_ID, rig=RIG)) as env:
        frames = env.reset(env.default_start())
        assert len(generated) == 1 and len(made) == 1  # one house for the simulator and its path finder
        assert len(rendered) == len(frames)  # colour, depth and semantic sensors share each frame
        assert env.simulator.embedded.house is standin.house_for(standin.EmbeddedHouseSpec(SEED, N_ROOMS))
        assert env.simulator.pathfinder.nav_grid is standin.nav_grid_for(standin.EmbeddedHouseSpec(SEED, N_ROOMS))
    assert env.simulator.embedded.closed
    with pytest.raises(RenderError):  # the simulator closed its renderer
        made[0].render(frames[0].world_T_cam, RIG.intrinsics)


def test_instance_labels_are_the_house_labels(env: HabitatEnv, house: House) -> None:
    assert env.has_semantic_sensor
    assert env.instance_labels() == dict(house.instance_labels)
    objects = env.simulator.semantic_scene.objects
    assert {o.semantic_id: o.category.name() for o in objects} == dict(house.instance_labels)


# -- navigation -----------------------------------------------------------------------------------
def test_bounds_are_the_nav_grid_extent(env: HabitatEnv, house: House, nav: NavGrid) -> None:
    lower, upper = env.simulator.pathfinder.get_bounds()
    assert lower.dtype == upper.dtype == np.float32 and lower.shape == upper.shape == (3,)
    assert lower[1] == upper[1] == 0.0
    corners = world_from_habitat(np.stack([lower, upper]).astype(np.float64))
    xmin, ymin, xmax, ymax = house.bounds_xy
    np.testing.assert_allclose([corners[:, 0].min(), corners[:, 1].min()], [xmin, ymin], atol=1e-6)
    assert xmax <= corners[:, 0].max() < xmax + CELL_M and ymax <= corners[:, 1].max() < ymax + CELL_M
    np.testing.assert_allclose(corners[:, 0].max() - corners[:, 0].min(), nav.shape[1] * CELL_M, atol=1e-5)


def test_navigability_and_distances_agree_with_the_nav_grid(env: HabitatEnv, nav: NavGrid) -> None:
    rng = np.random.default_rng(0)
    on_grid = np.array([nav.random_navigable_point(rng) for _ in range(6)])
    off_grid = np.array([[-3.0, 2.0], [20.0, 20.0], *(rng.uniform(0.0, 6.0, size=(40, 2)))])
    points = np.vstack([on_grid, off_grid, _small_region_point(nav)])
    expected = nav.is_navigable(points)
    assert expected.sum() > len(on_grid) and not expected.all()
    np.testing.assert_array_equal(env.is_navigable(points), expected)
    for a, b in zip(on_grid[:3], on_grid[3:]):
        assert env.geodesic_distance(a, b) == pytest.approx(nav.geodesic_distance(a, b), abs=CELL_M)
        assert env.geodesic_distance(a, b) > np.linalg.norm(b - a) - 1e-6
    assert env.geodesic_distance(on_grid[0], _small_region_point(nav)) == math.inf
    assert nav.geodesic_distance(on_grid[0], _small_region_point(nav)) == math.inf


def test_path_finder_snaps_into_the_largest_region_and_seeds_its_points(env: HabitatEnv, nav: NavGrid) -> None:
    pathfinder = env.simulator.pathfinder
    assert pathfinder.is_loaded
    cut_off = _small_region_point(nav)
    assert pathfinder.is_navigable(habitat_from_world([*cut_off, 0.0]))
    assert not pathfinder.is_navigable(habitat_from_world([*cut_off, 1.0]))  # 1 m above the floor
    snapped = pathfinder.snap_point(habitat_from_world([*cut_off, 0.0]).astype(np.float32))
    snapped_xy = world_from_habitat(snapped.astype(np.float64))[:2]
    assert snapped[1] == 0.0 and nav.largest_component_mask[tuple(nav.world_to_cell(snapped_xy))]
    assert np.isnan(pathfinder.snap_point(np.array([30.0, 0.0, -30.0], np.float32))).all()
    draws = []
    for _ in range(2):
        pathfinder.seed(7)
        draws.append([pathfinder.get_random_navigable_point() for _ in range(5)])
    np.testing.assert_array_equal(draws[0], draws[1])
    for point in draws[0]:
        xy = world_from_habitat(np.asarray(point, np.float64))[:2]
        assert point[1] == 0.0 and nav.largest_component_mask[tuple(nav.world_to_cell(xy))]


def test_move_walks_along_the_nav_grid(env: HabitatEnv, embedded: EmbeddedEnv, nav: NavGrid) -> None:
    start = _start(embedded)
    env.reset(start)
    embedded.reset(start)
    goal = nav.snap_to_largest_component(np.array([6.5, 1.0]))  # the bathroom, through a doorway
    route = nav.shortest_path(start.translation[:2], goal)
    assert route.length_m > 3.0 and len(route.points) > 2  # a walk of several steps around corners
    walked = 0.0
    while not np.allclose(env.position_xy, goal, atol=1e-5):
        result, reference = env.step(MoveTo(*goal)), embedded.step(MoveTo(*goal))
        np.testing.assert_allclose(result.agent_pose.matrix, reference.agent_pose.matrix, atol=1e-5)
        assert result.path_length_m == pytest.approx(reference.path_length_m, abs=1e-5)
        assert result.path_length_m <= 1.0 + 1e-6 and bool(nav.is_navigable(env.position_xy))
        walked += result.path_length_m
        assert env.step_count < 20
    assert env.step_count == math.ceil(walked - 1e-9)  # whole metres but the last step
    assert walked == pytest.approx(route.length_m, abs=2 * CELL_M)  # each step plans anew from where it is
    assert env.path_length_m == pytest.approx(walked)


# -- sensors placed explicitly ----------------------------------------------------------------------
def test_sensor_states_given_explicitly_render_that_pose(
    fake_habitat_sim: ModuleType, env: HabitatEnv, embedded: EmbeddedEnv, house: House
) -> None:
    start = _start(embedded)
    env.reset(start)
    agent, sim = env.simulator.get_agent(0), env.simulator
    normal = sim.get_sensor_observations()
    uuids = [spec.uuid for spec in agent.agent_config.sensor_specifications]
    assert uuids == ["color_sensor", "depth_sensor", "semantic_sensor"]

    target = camera_pose_from_yaw_pitch([*_start(embedded).translation[:2] + [0.3, -0.2], 1.1], 2.5, -0.2)
    position, rotation = _habitat_pose(target)
    body = agent.get_state()
    state = fake_habitat_sim.AgentState(body.position + np.array([0.5, 0.0, 0.0]), body.rotation)
    q = fake_habitat_sim.agent.Quaternion(rotation[3], *rotation[:3])
    state.sensor_states = {
        "color_sensor": fake_habitat_sim.SixDOFPose(position, q),
        "depth_sensor": fake_habitat_sim.SixDOFPose(position, rotation.tolist()),
        "semantic_sensor": fake_habitat_sim.SixDOFPose(position, rotation.tolist()),
    }
    agent.set_state(state, infer_sensor_states=False)

    reported = agent.get_state()
    np.testing.assert_allclose(reported.position, state.position)
    for uuid in uuids:
        np.testing.assert_allclose(reported.sensor_states[uuid].position, position, atol=1e-9)
        got = reported.sensor_states[uuid].rotation
        assert Rotation.from_quat([got.x, got.y, got.z, got.w]).approx_equal(Rotation.from_quat(rotation), atol=1e-9)
    frames = sim.get_sensor_observations()
    with make_renderer(house.boxes(), RenderConfig(backend="numpy")) as renderer:
        expected = renderer.render(target, RIG.intrinsics)
    assert frames["color_sensor"].dtype == np.uint8 and (frames["color_sensor"][..., 3] == 255).all()
    np.testing.assert_array_equal(frames["color_sensor"][..., :3], expected.rgb)
    np.testing.assert_allclose(frames["depth_sensor"], expected.depth, atol=1e-5)
    assert frames["semantic_sensor"].dtype == np.uint32
    assert (frames["semantic_sensor"] == expected.instance_ids).mean() >= 0.99
    assert not np.allclose(frames["depth_sensor"], normal["depth_sensor"], atol=0.05)

    moved = fake_habitat_sim.AgentState(body.position + np.array([0.0, 0.0, -0.4]), body.rotation)
    agent.set_state(moved, reset_sensors=False)  # placed sensors ride along with the body
    np.testing.assert_allclose(
        agent.get_state().sensor_states["depth_sensor"].position, position + np.array([-0.5, 0.0, -0.4]), atol=1e-9
    )

    agent.set_state(body)  # a plain set_state returns the sensors to their specs
    np.testing.assert_allclose(
        agent.get_state().sensor_states["depth_sensor"].position,
        np.asarray(body.position) + [0.0, RIG.height_m, 0.0],
        atol=1e-6,
    )
    again = sim.get_sensor_observations()
    for uuid in uuids:
        np.testing.assert_array_equal(again[uuid], normal[uuid])

    with pytest.raises(KeyError, match="no sensor"):
        state.sensor_states = {"thermal_sensor": fake_habitat_sim.SixDOFPose(position, rotation.tolist())}
        agent.set_state(state, infer_sensor_states=False)


# -- what the agent loop needs of HabitatEnv ---------------------------------------------------
def test_render_pose_renders_any_camera_pose_without_moving_the_agent(env: HabitatEnv, embedded: EmbeddedEnv) -> None:
    start = _start(embedded)
    env.reset(start)
    embedded.reset(start)
    before = env.agent_pose.matrix.copy()
    pose = camera_pose_from_yaw_pitch([*(start.translation[:2] + [0.3, -0.2]), 1.1], 2.1, math.radians(-20.0))
    ours, theirs = env.render_pose(pose), embedded.render_pose(pose)
    np.testing.assert_allclose(ours.world_T_cam.matrix, pose.matrix, atol=1e-9)
    np.testing.assert_allclose(ours.depth, theirs.depth, atol=1e-4)
    assert np.mean(ours.instance_ids == theirs.instance_ids) >= 0.99
    assert np.abs(ours.rgb.astype(int) - theirs.rgb.astype(int)).mean() < 2.0
    np.testing.assert_array_equal(env.agent_pose.matrix, before)
    # the next step's views are the rig's again, not the explicit pose
    forward = env.observe()[-1]
    np.testing.assert_allclose(forward.world_T_cam.matrix, embedded.observe()[-1].world_T_cam.matrix, atol=1e-5)
    with pytest.raises(ConfigError, match="intrinsics"):
        env.render_pose(pose, RigConfig(width=32, height=24).intrinsics)


def test_scene_bounds_cover_the_navigable_floor(env: HabitatEnv, nav: NavGrid) -> None:
    xmin, ymin, xmax, ymax = env.scene_bounds_xy
    free = nav.cell_to_world(np.argwhere(nav.free_mask))
    assert xmin < xmax and ymin < ymax
    assert (free[:, 0] >= xmin - CELL_M).all() and (free[:, 0] <= xmax + CELL_M).all()
    assert (free[:, 1] >= ymin - CELL_M).all() and (free[:, 1] <= ymax + CELL_M).all()
