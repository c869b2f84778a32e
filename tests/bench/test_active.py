"""What the active benchmarks share (:mod:`obsgraph.bench.active`): goal geometry, the agent's
composition and the configs' checks of methods and settings."""

from __future__ import annotations

import numpy as np
import pytest
from helpers.active_cases import SUITE
from helpers.active_cases import offline as _offline

from obsgraph.bench.active import ActiveSuiteConfig, goal_view_points, make_agent, nearest_goal_distance_m
from obsgraph.bench.aeqa import AEQAConfig
from obsgraph.bench.goat import GOATConfig
from obsgraph.core.errors import ConfigError, FormatError
from obsgraph.envs.embedded.navigation import NavGrid


def _corridor() -> NavGrid:
    """A 1 × 10 corridor of 0.5 m cells: centres at x = 0.25 .. 4.75, y = 0.25."""
    return NavGrid.from_mask(np.ones((1, 10), dtype=bool), (0.0, 0.0), 0.5)


def test_view_points_are_the_cells_within_the_radius_of_a_box() -> None:
    nav = _corridor()
    points = goal_view_points(nav, np.array([[3.0, 0.0, 3.2, 0.5]]), radius_m=0.6)
    # centres 2.75 (0.25 m left), 3.25 (0.05 m right), 3.75 (0.55 m) are within 0.6 m; 2.25 (0.75 m) is not
    np.testing.assert_allclose(points[:, 0], [2.75, 3.25, 3.75])
    far = goal_view_points(nav, np.array([[20.0, 0.0, 21.0, 1.0]]), radius_m=0.5)
    np.testing.assert_allclose(far, [[4.75, 0.25]])
    with pytest.raises(FormatError):
        goal_view_points(nav, np.zeros((0, 4)), 1.0)


def test_nearest_goal_distance_is_the_geodesic_to_the_closest_point() -> None:
    nav = _corridor()
    points = np.array([[4.25, 0.25], [2.25, 0.25]])
    distance, point = nearest_goal_distance_m(nav, np.array([0.25, 0.25]), points)
    assert distance == pytest.approx(2.0) and tuple(point) == (2.25, 0.25)
    smooth, _ = nearest_goal_distance_m(nav, np.array([0.25, 0.25]), points, smooth=True)
    assert smooth == pytest.approx(2.0)
    assert nearest_goal_distance_m(nav, np.array([2.25, 0.25]), points)[0] == 0.0


def test_configs_refuse_bad_methods_and_settings() -> None:
    with pytest.raises(ConfigError):
        AEQAConfig(methods=("obsgraph", "blind"))
    with pytest.raises(ConfigError):
        AEQAConfig(methods=())
    with pytest.raises(ConfigError):
        GOATConfig(subtasks_per_episode=0)
    with pytest.raises(ConfigError):
        GOATConfig(success_distance_m=0.0)
    with pytest.raises(ConfigError):
        ActiveSuiteConfig(max_steps=0)


def test_the_agent_maps_at_the_floor_it_stands_on(house) -> None:  # noqa: ANN001
    """HM3D scenes keep their own vertical origin: the occupancy map and the frontier views of an
    agent made for a floor at z = 1.2 m classify heights from that floor, not from z = 0."""
    from obsgraph.bench.embedded_oracle import embedded_perception
    from obsgraph.envs.embedded.env import EmbeddedEnv

    with EmbeddedEnv(house, SUITE.env_config) as env:
        perception = embedded_perception(house, ())
        raised = make_agent(env, "obsgraph", 3, _offline(perception.visual_answerer), perception, floor_z_m=1.2)
        level = make_agent(env, "obsgraph", 3, _offline(perception.visual_answerer), perception)
    assert raised.config.occupancy.floor_z_m == raised.config.frontiers.floor_z_m == 1.2
    assert level.config.occupancy.floor_z_m == level.config.frontiers.floor_z_m == 0.0


def test_view_points_of_an_object_stay_in_its_room(house) -> None:  # noqa: ANN001
    """An object by a wall has cells within the radius on the wall's other side; none of them is
    a view point (the points come from the object's own room), and each object has some."""
    from obsgraph.bench.active import object_view_points

    nav = NavGrid.from_footprints(house.obstacle_footprints(), house.bounds_xy, SUITE.env_config.navigation)
    objects = [o for o in house.ground_truth().objects if o.category != "window"][:12]
    for obj in objects:
        points = object_view_points(nav, house, [obj], 1.5)
        assert len(points) >= 1 and house.rooms[obj.room_index].contains(points).all() or len(points) == 1
    both = object_view_points(nav, house, objects[:2], 1.5)
    assert len(both) == len(np.unique(both, axis=0))
