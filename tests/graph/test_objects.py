"""The object layer: back-projection, denoising, association, merging, cleanup, visibility, state.

The scenes are rectangular patches on planes ``x = const`` (facing a camera that looks along +x),
rendered analytically by ray casting, so every depth value, mask and box is known exactly.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass

import numpy as np
import pytest
from helpers.patch_scene import cast
from hypothesis import given, settings
from hypothesis import strategies as st
from sklearn.cluster import DBSCAN

from obsgraph.core import (
    ConfigError,
    Detection,
    FormatError,
    Intrinsics,
    NodeNotFound,
    Observation,
    Pose,
    camera_pose_from_yaw_pitch,
    config_from_dict,
    config_to_dict,
    object_id,
)
from obsgraph.graph.objects import (
    ObjectLayer,
    ObjectLayerConfig,
    ObjectLayerState,
    ObjectMerge,
    dbscan_labels,
    voxel_downsample,
)

INTRINSICS = Intrinsics.from_hfov(320, 240, 90.0)  # fx = fy = 160, principal point (160, 120)


@dataclass(frozen=True)
class Patch:
    """A rectangle on the plane ``x = x_m`` spanning ``y_m`` × ``z_m`` (world, metres)."""

    x_m: float
    y_m: tuple[float, float]
    z_m: tuple[float, float]
    label: str = "thing"
    confidence: float = 0.9
    embedding: tuple[float, ...] | None = None
    instance_id: int | None = None


def unit(*values: float) -> np.ndarray:
    """The float32 unit vector along ``values``."""
    vector = np.asarray(values, np.float32)
    return (vector / np.linalg.norm(vector)).astype(np.float32)


def render(
    patches: list[Patch], world_T_cam: Pose, intrinsics: Intrinsics = INTRINSICS
) -> tuple[np.ndarray, np.ndarray]:
    """Depth (0 where nothing is hit) and the index of the visible patch per pixel (-1: none)."""
    return cast(patches, world_T_cam, intrinsics)


def frame(
    patches: list[Patch],
    world_T_cam: Pose,
    frame_index: int,
    overrides: dict[int, dict[str, object]] | None = None,
) -> tuple[Observation, list[Detection]]:
    """An observation and one oracle detection per visible patch (``overrides`` patch fields per patch)."""
    depth, visible = render(patches, world_T_cam)
    rgb = np.random.default_rng(frame_index).integers(0, 256, (*depth.shape, 3), dtype=np.uint8)
    observation = Observation(rgb, depth, world_T_cam, INTRINSICS, frame_index=frame_index)
    detections = []
    for k, patch in enumerate(patches):
        mask = visible == k
        if not mask.any():
            continue
        fields = {"label": patch.label, "confidence": patch.confidence, "embedding": patch.embedding}
        fields.update((overrides or {}).get(k, {}))
        rows, cols = np.nonzero(mask)
        embedding = fields["embedding"]
        detections.append(
            Detection(
                frame_index=frame_index,
                mask=mask,
                box_xyxy=(int(cols.min()), int(rows.min()), int(cols.max()) + 1, int(rows.max()) + 1),
                label=str(fields["label"]),
                confidence=float(fields["confidence"]),  # type: ignore[arg-type]
                instance_id=patch.instance_id,
                embedding=None if embedding is None else unit(*embedding),  # type: ignore[misc]
            )
        )
    return observation, detections


POSE_A = camera_pose_from_yaw_pitch([0.0, 0.0, 1.0], yaw=0.0)
POSE_B = camera_pose_from_yaw_pitch([0.05, 0.06, 1.0], yaw=0.04)
#: Pixel boxes at POSE_A: SOFA u, v in [104, 136) (1024 px at 2 m); TABLE u in [179, 211), v in [120, 152).
SOFA = Patch(2.0, (0.3, 0.7), (0.8, 1.2), "sofa", 0.9, (1.0, 0.1, 0.0, 0.0), instance_id=11)
TABLE = Patch(2.5, (-0.8, -0.3), (0.5, 1.0), "table", 0.8, (0.0, 0.0, 1.0, 0.1), instance_id=12)
LAMP = Patch(1.5, (-0.2, 0.0), (1.2, 1.4), "lamp", 0.7, (0.0, 1.0, 0.0, 0.0), instance_id=13)
FAR = Patch(4.0, (-0.3, 0.3), (1.5, 2.0), "picture", 0.9, (0.0, 0.0, 0.0, 1.0))


def grid_scene(n_columns: int = 5, n_rows: int = 3, margin_px: int = 8) -> list[Patch]:
    """One patch per cell of an n_columns × n_rows pixel grid at POSE_A, 1.5-2.6 m away (the timing scene)."""
    patches = []
    cell_w, cell_h = INTRINSICS.width // n_columns, INTRINSICS.height // n_rows
    for r in range(n_rows):
        for c in range(n_columns):
            k = r * n_columns + c
            x = 1.5 + 0.08 * k
            u0, u1 = c * cell_w + margin_px, (c + 1) * cell_w - margin_px
            v0, v1 = r * cell_h + margin_px, (r + 1) * cell_h - margin_px
            y_m = (-(u1 - INTRINSICS.cx) / INTRINSICS.fx * x, -(u0 - INTRINSICS.cx) / INTRINSICS.fx * x)
            z_m = (1.0 - (v1 - INTRINSICS.cy) / INTRINSICS.fy * x, 1.0 - (v0 - INTRINSICS.cy) / INTRINSICS.fy * x)
            patches.append(Patch(x, y_m, z_m, f"class{k}", 0.9, tuple(np.eye(16)[k] + 0.05)))
    return patches


def fuse(layer: ObjectLayer, patches: list[Patch], pose: Pose, frame_index: int, overrides=None):
    """Render a frame, fuse it into ``layer``; the update, the observation and the detections."""
    observation, detections = frame(patches, pose, frame_index, overrides)
    return layer.update(observation, detections), observation, detections


def test_config_defaults_are_3dmem_and_strict() -> None:
    config = ObjectLayerConfig()
    assert (config.voxel_size_m, config.dbscan_eps_m, config.dbscan_min_points) == (0.01, 0.1, 10)
    assert (config.max_points_per_detection, config.min_points, config.overlap_radius_m) == (5000, 16, 0.025)
    assert (config.sim_threshold, config.box_expand_m, config.max_detection_distance_m) == (1.2, 0.02, 3.5)
    assert (config.cleanup_every_frames, config.merge_overlap, config.merge_visual) == (12, 0.7, 0.7)
    assert (config.filter_far_distance_m, config.filter_far_min_detections, config.crop_padding_px) == (3.5, 2, 20)
    assert config_from_dict(ObjectLayerConfig, config_to_dict(config)) == config
    with pytest.raises(ConfigError, match="unknown"):
        config_from_dict(ObjectLayerConfig, {"voxel_m": 0.02})
    with pytest.raises(ConfigError, match="voxel_size_m"):
        ObjectLayerConfig(voxel_size_m=0.0)
    with pytest.raises(ConfigError, match="max_depth_m"):
        ObjectLayerConfig(min_depth_m=3.0, max_depth_m=2.0)
    with pytest.raises(ConfigError, match="min_points"):
        config_from_dict(ObjectLayerConfig, {"min_points": 0})


def test_voxel_downsample_takes_the_mean_per_voxel() -> None:
    points = [[0.001, 0.0, 0.0], [0.009, 0.002, 0.0], [0.015, 0.0, 0.0], [-0.004, 0.0, 0.0]]
    out = voxel_downsample(points, 0.01)
    assert out.dtype == np.float32
    np.testing.assert_allclose(out, [[-0.004, 0, 0], [0.005, 0.001, 0], [0.015, 0, 0]], atol=1e-7)
    assert voxel_downsample(np.zeros((0, 3)), 0.01).shape == (0, 3)
    with pytest.raises(FormatError):
        voxel_downsample(np.zeros((4, 2)), 0.01)


@settings(max_examples=40, deadline=None)
@given(
    cells=st.lists(st.tuples(st.integers(0, 8), st.integers(0, 8), st.integers(0, 2)), min_size=1, max_size=60),
    weights=st.lists(st.integers(1, 4), min_size=60, max_size=60),
    eps=st.sampled_from([1.5, 2.5]),
    min_weight=st.integers(1, 8),
)
def test_dbscan_labels_equal_sklearn(cells, weights, eps, min_weight) -> None:
    # Integer coordinates and half-integer radii: no distance is ever exactly eps.
    points = np.asarray(cells, np.float64)
    w = np.asarray(weights[: len(points)], np.float64)
    expected = DBSCAN(eps=eps, min_samples=min_weight).fit_predict(points, sample_weight=w)
    np.testing.assert_array_equal(dbscan_labels(points, eps, min_weight, w), expected)


def test_dbscan_labels_by_hand() -> None:
    # Three points 1 apart, one at 10: with eps 1.5 and 2 samples the chain is a cluster, the far one noise.
    points = [[0, 0, 0], [1, 0, 0], [2, 0, 0], [10, 0, 0]]
    assert dbscan_labels(points, 1.5, 2).tolist() == [0, 0, 0, -1]
    # With 3 samples only the middle point is core; the ends are its border points.
    assert dbscan_labels(points, 1.5, 3).tolist() == [0, 0, 0, -1]
    assert dbscan_labels(points, 1.5, 4).tolist() == [-1, -1, -1, -1]
    # Two clusters, each with border points; clusters are numbered by their first core point.
    two = [[x, 0, 0] for x in (0, 1, 2, 10, 11, 12)]
    assert dbscan_labels(two, 1.5, 3).tolist() == [0, 0, 0, 1, 1, 1]
    # 2.8 is a border point of both clusters (1.4 from a core of each): it takes the smaller label.
    line = [[x, 0, 0] for x in (0.0, 0.5, 1.0, 1.4, 2.8, 4.2, 4.6, 5.1, 5.6)]
    assert dbscan_labels(line, 1.45, 4).tolist() == [0, 0, 0, 0, 0, 1, 1, 1, 1]
    with pytest.raises(FormatError):
        dbscan_labels(points, 1.5, 2, sample_weight=[1, 2])


def test_two_frames_of_the_same_scene_give_two_matched_objects() -> None:
    layer = ObjectLayer()
    first, observation, detections = fuse(layer, [SOFA, TABLE], POSE_A, 10)
    assert first.created == (0, 1) and first.matched == () and first.detection_object_indices == (0, 1)
    assert [d.box_xyxy for d in detections] == [(104, 104, 136, 136), (179, 120, 211, 152)]
    sofa = layer.get_object(0)
    assert len(sofa.points) == 1024  # 32 x 32 pixels 1.25 cm apart: one 1 cm voxel each
    np.testing.assert_allclose(sofa.bbox_min, [2.0, 0.30625, 0.80625], atol=1e-5)  # pixel centres
    np.testing.assert_allclose(sofa.bbox_max, [2.0, 0.69375, 1.19375], atol=1e-5)
    second, _, _ = fuse(layer, [SOFA, TABLE, LAMP], POSE_B, 20)
    assert second.matched == (0, 1) and second.created == (2,)
    assert second.detection_object_indices == (0, 1, 2) and second.frame_row == 1
    assert sorted(layer.objects) == [0, 1, 2]
    sofa, table, lamp = (layer.get_object(i) for i in range(3))
    assert (sofa.label, table.label, lamp.label) == ("sofa", "table", "lamp")
    assert sofa.node_id == object_id(0) and str(lamp.node_id) == "O2"
    assert sofa.n_detections == 2 and sofa.frame_indices == (10, 20) and lamp.frame_indices == (20,)
    assert sofa.instance_id == 11 and sofa.instance_votes[0].count == 2
    np.testing.assert_allclose(table.center, [2.5, -0.55, 0.75], atol=0.02)
    assert layer.frame_indices == (10, 20) and layer.get_frame_row(20) == 1 and layer.find_frame_row(15) is None
    matrix = layer.visibility()
    assert matrix.dtype == np.bool_ and matrix.shape == (2, 3)
    np.testing.assert_array_equal(matrix.toarray(), [[True, True, False], [True, True, True]])
    assert layer.objects_in_frame(10) == (0, 1) and layer.objects_in_frame(20) == (0, 1, 2)
    with pytest.raises(NodeNotFound):
        layer.objects_in_frame(15)


def test_dropped_detections_too_far_or_too_few_points() -> None:
    observation, detections = frame([SOFA, FAR], POSE_A, 0)
    tiny_mask = np.zeros_like(detections[0].mask)
    tiny_mask[110:113, 110:113] = True  # 9 pixels on the sofa
    tiny = Detection(0, tiny_mask, (110, 110, 113, 113), "cup", 0.9, embedding=unit(1.0, 0.1, 0.0, 0.0))
    update = ObjectLayer().update(observation, [*detections, tiny])
    assert update.detection_object_indices == (0, None, None) and update.created == (0,)
    # Every knob works: a longer range keeps the far patch, a lower minimum keeps the tiny one.
    permissive = ObjectLayer(ObjectLayerConfig(max_detection_distance_m=5.0, min_points=4))
    update = permissive.update(observation, [*detections, tiny])
    assert update.detection_object_indices == (0, 1, 2)
    # Depth outside (min_depth_m, max_depth_m] is invalid.
    for config in (ObjectLayerConfig(max_depth_m=1.9), ObjectLayerConfig(min_depth_m=2.1)):
        assert ObjectLayer(config).update(observation, detections[:1]).detection_object_indices == (None,)


def test_detections_of_one_frame_may_share_an_object_and_the_best_sighting_is_kept() -> None:
    layer = ObjectLayer()
    fuse(layer, [SOFA], POSE_A, 0)
    observation, detections = frame([SOFA], POSE_A @ Pose.from_translation([0.01, 0.0, 0.0]), 1)
    whole = detections[0]
    halves = []
    for columns, confidence in ((slice(118, None), 0.9), (slice(None, 118), 0.5)):
        mask = np.zeros_like(whole.mask)
        mask[:, columns] = whole.mask[:, columns]
        rows, cols = np.nonzero(mask)
        box = (int(cols.min()), int(rows.min()), int(cols.max()) + 1, int(rows.max()) + 1)
        halves.append(Detection(1, mask, box, "sofa", confidence, embedding=whole.embedding))
    assert halves[0].area_px * 0.9 > halves[1].area_px * 0.5
    update = layer.update(observation, halves)
    assert update.detection_object_indices == (0, 0) and update.matched == (0,)
    assert layer.get_object(0).n_detections == 3 and layer.get_object(0).frame_indices == (0, 1)
    assert layer.find_sighting(1, 0).detection_index == 0  # the larger area x confidence
    assert layer.visibility().nnz == 2


def test_max_points_per_detection_strides_the_pixels() -> None:
    layer = ObjectLayer(ObjectLayerConfig(max_points_per_detection=100))
    fuse(layer, [SOFA], POSE_A, 0)
    assert len(layer.get_object(0).points) == 94  # every 11th of 1024 pixels


def test_denoising_drops_flying_pixels() -> None:
    observation, detections = frame([SOFA], POSE_A, 0)
    depth = observation.depth.copy()
    depth[104:107, 104:107] = 3.5  # 9 mask pixels 1.5 m behind the sofa
    noisy = Observation(observation.rgb, depth, observation.world_T_cam, INTRINSICS, frame_index=0)
    for cell in (0.05, 0.0):
        layer = ObjectLayer(ObjectLayerConfig(dbscan_cell_m=cell))
        layer.update(noisy, detections)
        sofa = layer.get_object(0)
        assert len(sofa.points) == 1024 - 9 and sofa.bbox_max[0] == pytest.approx(2.0, abs=1e-5)


def test_class_votes_accumulate_with_ties_broken_by_confidence_then_name() -> None:
    layer = ObjectLayer()
    fuse(layer, [SOFA], POSE_A, 0)
    fuse(layer, [SOFA], POSE_B, 1, {0: {"label": "throne", "confidence": 0.95}})
    sofa = layer.get_object(0)
    assert sofa.label == "throne"  # 1 vote each; 0.95 > 0.9
    assert [(v.label, v.count) for v in sofa.class_votes] == [("throne", 1), ("sofa", 1)]
    assert sofa.confidence == 0.95
    fuse(layer, [SOFA], camera_pose_from_yaw_pitch([0.1, -0.05, 1.0], yaw=-0.03), 2, {0: {"confidence": 0.5}})
    sofa = layer.get_object(0)
    assert sofa.label == "sofa" and sofa.class_votes[0].count == 2
    assert sofa.class_votes[0].confidence_sum == pytest.approx(1.4)
    tie = ObjectLayer()
    fuse(tie, [SOFA], POSE_A, 0)
    fuse(tie, [SOFA], POSE_B, 1, {0: {"label": "armchair"}})
    assert tie.get_object(0).label == "armchair"  # same count, same confidence: alphabetical


def test_fused_embedding_is_the_detection_weighted_mean() -> None:
    e1, e2, e3 = (1.0, 0.2, 0.0, 0.0), (1.0, 0.0, 0.3, 0.0), (0.8, 0.0, 0.0, 0.5)
    layer = ObjectLayer()
    fuse(layer, [SOFA], POSE_A, 0, {0: {"embedding": e1}})
    fuse(layer, [SOFA], POSE_B, 1, {0: {"embedding": e2}})
    fuse(layer, [SOFA], camera_pose_from_yaw_pitch([0.1, -0.05, 1.0], yaw=-0.03), 2, {0: {"embedding": e3}})
    mean2 = unit(*e1).astype(float) + unit(*e2)
    mean2 /= np.linalg.norm(mean2)
    expected = 2 * mean2 + unit(*e3)
    np.testing.assert_allclose(layer.get_object(0).embedding, expected / np.linalg.norm(expected), atol=1e-6)
    np.testing.assert_allclose(layer.view_embedding(1, 0), unit(*e2))
    assert layer.view_embedding(1, 5) is None and layer.view_embedding(7, 0) is None


def test_missing_embeddings_need_geometry_only_threshold_and_do_not_count_in_the_mean() -> None:
    e1, e3 = (1.0, 0.2, 0.0, 0.0), (0.8, 0.0, 0.0, 0.5)
    default = ObjectLayer()
    fuse(default, [SOFA], POSE_A, 0, {0: {"embedding": e1}})
    update, _, _ = fuse(default, [SOFA], POSE_B, 1, {0: {"embedding": None}})
    assert update.created == (1,)  # spatial 1.0 + visual 0 never exceeds 1.2
    assert default.get_object(1).embedding is None and default.view_embedding(1, 1) is None
    geometric = ObjectLayer(ObjectLayerConfig(sim_threshold=0.9))
    fuse(geometric, [SOFA], POSE_A, 0, {0: {"embedding": e1}})
    assert fuse(geometric, [SOFA], POSE_B, 1, {0: {"embedding": None}})[0].matched == (0,)
    fuse(geometric, [SOFA], camera_pose_from_yaw_pitch([0.1, -0.05, 1.0], yaw=-0.03), 2, {0: {"embedding": e3}})
    expected = unit(*e1).astype(float) + unit(*e3)  # the detection without embedding has no weight
    np.testing.assert_allclose(geometric.get_object(0).embedding, expected / np.linalg.norm(expected), atol=1e-6)
    assert geometric.get_object(0).n_detections == 3


def test_candidates_need_intersecting_grown_boxes() -> None:
    left = Patch(2.0, (0.33, 0.7), (0.8, 1.2), "shelf", 0.9, (1.0, 0.0, 0.0, 0.0))
    right = Patch(2.0, (-0.1, 0.3), (0.8, 1.2), "shelf", 0.9, (1.0, 0.0, 0.0, 0.0))  # 3 cm gap
    # Within 10 cm of the other patch: ~(0.1 - 0.03) / 0.4 of the points, so spatial ~0.17.
    for box_expand_m, expected in ((0.02, (0,)), (0.0, ())):
        layer = ObjectLayer(ObjectLayerConfig(overlap_radius_m=0.1, sim_threshold=1.1, box_expand_m=box_expand_m))
        fuse(layer, [left], POSE_A, 0)
        assert fuse(layer, [right], POSE_A, 1)[0].matched == expected
    # 4 of the 40 cm overlap (+ the 2.5 cm radius): spatial ~0.16, + visual 1 < 1.2 -> a new object.
    shifted = Patch(2.0, (0.66, 1.06), (0.8, 1.2), "sofa", 0.9, SOFA.embedding)
    layer = ObjectLayer()
    fuse(layer, [SOFA], POSE_A, 0)
    assert fuse(layer, [shifted], POSE_A, 1)[0].created == (1,)
    tight = ObjectLayer(ObjectLayerConfig(overlap_radius_m=1e-4))
    fuse(tight, [SOFA], POSE_A, 0)
    assert fuse(tight, [SOFA], POSE_B, 1)[0].created == (1,)  # no point within 0.1 mm: spatial ~0


#: A wide patch cut by the left image border at POSE_A (80 x 64 px), whole at POSE_WIDE (120 x 64 px).
WALL_ART = Patch(2.0, (1.0, 2.5), (0.6, 1.4), "painting", 0.9, (0.3, 0.0, 1.0, 0.0))
POSE_WIDE = camera_pose_from_yaw_pitch([0.0, 0.8, 1.0], yaw=0.0)


def test_best_crop_prefers_untruncated_detections_then_area_times_confidence() -> None:
    layer = ObjectLayer()
    _, observation, detections = fuse(layer, [WALL_ART], POSE_A, 0)
    assert detections[0].box_xyxy == (0, 88, 80, 152) and detections[0].touches_border
    crop = layer.get_object(0).best_crop
    assert crop.frame_index == 0 and crop.crop_box_xyxy == (0, 68, 100, 172)
    np.testing.assert_array_equal(crop.pixels, observation.rgb[68:172, 0:100])
    # Whole but at a low confidence: 7680 px x 0.3 < 5120 px x 0.9, and it still wins.
    update, observation, detections = fuse(layer, [WALL_ART], POSE_WIDE, 1, {0: {"confidence": 0.3}})
    assert update.matched == (0,) and detections[0].box_xyxy == (24, 88, 144, 152)
    crop = layer.get_object(0).best_crop
    assert (crop.frame_index, crop.score, crop.touches_border) == (1, pytest.approx(7680 * 0.3), False)
    assert crop.crop_box_xyxy == (4, 68, 164, 172) and not crop.pixels.flags.writeable
    np.testing.assert_array_equal(crop.pixels, observation.rgb[68:172, 4:164])
    # Another whole view: the higher score wins; a truncated one does not, whatever its score.
    fuse(layer, [WALL_ART], POSE_WIDE @ Pose.from_translation([0.0, 0.0, -0.01]), 2, {0: {"confidence": 0.8}})
    fuse(layer, [WALL_ART], camera_pose_from_yaw_pitch([0.0, 0.0, 1.0], yaw=0.01), 3, {0: {"confidence": 1.0}})
    assert layer.get_object(0).best_crop.frame_index == 2
    padless = ObjectLayer(ObjectLayerConfig(crop_padding_px=0))
    fuse(padless, [SOFA], POSE_A, 0)
    assert padless.get_object(0).best_crop.crop_box_xyxy == (104, 104, 136, 136)


def duplicated_layer(**config) -> tuple[ObjectLayer, object]:
    """SOFA and TABLE seen twice with matching disabled, then cleaned up (every 2 frames)."""
    layer = ObjectLayer(ObjectLayerConfig(sim_threshold=10.0, cleanup_every_frames=2, **config))
    first = fuse(layer, [SOFA, TABLE], POSE_A, 0)[0]
    assert first.created == (0, 1) and not first.cleaned_up
    overrides = {0: {"confidence": 0.6, "embedding": (1.0, 0.12, 0.0, 0.0)}, 1: {"confidence": 0.95}}
    return layer, fuse(layer, [SOFA, TABLE], POSE_B, 1, overrides)[0]


def test_cleanup_merges_duplicates_into_the_more_confident_object() -> None:
    layer, update = duplicated_layer()
    assert update.created == (2, 3) and update.cleaned_up
    assert set(update.merged) == {ObjectMerge(2, 0), ObjectMerge(1, 3)}  # sofa 0.9 > 0.6, table 0.95 > 0.8
    assert update.removed == () and sorted(layer.objects) == [0, 3]
    assert not layer.has_object(2) and layer.find_object(1) is None
    with pytest.raises(NodeNotFound, match="O2"):
        layer.get_object(2)
    sofa, table = layer.get_object(0), layer.get_object(3)
    assert sofa.n_detections == 2 and sofa.frame_indices == (0, 1) and table.frame_indices == (0, 1)
    assert sofa.confidence == 0.9 and table.confidence == 0.95 and table.label == "table"
    expected = [[True, False, False, True], [True, False, False, True]]
    np.testing.assert_array_equal(layer.visibility().toarray(), expected)
    assert layer.objects_in_frame(0) == (0, 3) and layer.objects_in_frame(1) == (0, 3)
    np.testing.assert_allclose(layer.view_embedding(1, 0), unit(1.0, 0.12, 0.0, 0.0))  # the sighting moved
    assert layer.find_sighting(1, 0).confidence == 0.6 and layer.find_sighting(0, 3).label == "table"
    later = fuse(layer, [LAMP], POSE_B, 2)[0]
    assert later.created == (4,)  # indices are never reused
    assert layer.visibility().shape == (3, 5)


def test_cleanup_merge_needs_similar_embeddings() -> None:
    _, update = duplicated_layer(merge_visual=0.9999)  # the sofa pair's cosine is 0.9999-: only the table merges
    assert update.merged == (ObjectMerge(1, 3),)
    _, update = duplicated_layer(merge_overlap=1.0, merge_stack_gap_m=0.0)  # overlap can never exceed 1
    assert update.merged == ()


FACING_BACK = camera_pose_from_yaw_pitch([4.0, 0.0, 1.0], yaw=np.pi)  # looks along -x from behind the patches


def test_cleanup_merges_the_two_faces_of_a_door_seen_from_both_rooms() -> None:
    """A 4-cm door seen from its front in one frame and from its back in the next: the faces are
    farther apart than one voxel, so association makes two objects; the cleanup's wider
    ``merge_radius_m`` makes them one (the split-door fault of the graph-quality benchmark)."""
    front = Patch(2.0, (-0.4, 0.4), (0.0, 2.0), "door", 0.9, (1.0, 0.2, 0.0, 0.0), instance_id=21)
    back = Patch(2.04, (-0.4, 0.4), (0.0, 2.0), "door", 0.9, (1.0, 0.2, 0.0, 0.0), instance_id=21)
    for radius, objects in ((0.025, 2), (ObjectLayerConfig().merge_radius_m, 1)):
        layer = ObjectLayer(ObjectLayerConfig(cleanup_every_frames=2, merge_radius_m=radius))
        assert fuse(layer, [front], POSE_A, 0)[0].created == (0,)
        update = fuse(layer, [back], FACING_BACK, 1)[0]
        assert update.created == (1,) and update.cleaned_up
        assert len(layer.objects) == objects
    assert update.merged == (ObjectMerge(1, 0),) and layer.get_object(0).n_detections == 2


def stacked_layer(shade: Patch, base: Patch, **config: float) -> ObjectLayer:
    layer = ObjectLayer(ObjectLayerConfig(cleanup_every_frames=2, **config))
    fuse(layer, [shade], POSE_A, 0)
    fuse(layer, [base], POSE_A, 1)
    return layer


def test_cleanup_merges_stacked_fragments_of_one_object() -> None:
    """A floor lamp whose shade one view keeps and whose base another keeps, half a metre apart:
    one label, one footprint, a small gap, so one object; not when the label differs, the gap
    is too large or the rule is off."""
    shade = Patch(2.0, (-0.2, 0.2), (1.2, 1.6), "lamp", 0.9, (0.0, 1.0, 0.1, 0.0), instance_id=31)
    base = Patch(2.0, (-0.1, 0.1), (0.0, 0.7), "lamp", 0.8, (0.0, 1.0, 0.1, 0.0), instance_id=31)
    layer = stacked_layer(shade, base)
    assert sorted(layer.objects) == [0] and layer.get_object(0).n_detections == 2
    assert len(stacked_layer(shade, base, merge_stack_gap_m=0.0).objects) == 2
    assert len(stacked_layer(shade, dataclasses.replace(base, label="plant")).objects) == 2
    assert len(stacked_layer(shade, dataclasses.replace(base, z_m=(0.0, 0.5))).objects) == 2  # a 0.7 m gap
    aside = dataclasses.replace(base, y_m=(0.15, 0.5))  # its footprint mostly beside the shade's
    assert len(stacked_layer(shade, aside).objects) == 2
    with pytest.raises(ConfigError, match="merge_footprint"):
        ObjectLayerConfig(merge_footprint=0.0)


def test_cleanup_removes_far_objects_seen_rarely() -> None:
    away = camera_pose_from_yaw_pitch([-3.0, 0.0, 1.0], yaw=np.pi)  # 5 m from the sofa, looking away
    layer = ObjectLayer(ObjectLayerConfig(cleanup_every_frames=2))
    fuse(layer, [SOFA], POSE_A, 0)
    update = fuse(layer, [SOFA], away, 1)[0]
    assert update.detection_object_indices == () and update.cleaned_up and update.removed == (0,)
    assert len(layer.objects) == 0 and layer.objects_in_frame(0) == ()
    assert layer.visibility().shape == (2, 1) and layer.visibility().nnz == 0
    for config in (
        ObjectLayerConfig(cleanup_every_frames=2, filter_far_min_detections=1),
        ObjectLayerConfig(cleanup_every_frames=2, filter_far_distance_m=6.0),
        ObjectLayerConfig(cleanup_every_frames=0),
    ):
        kept = ObjectLayer(config)
        fuse(kept, [SOFA], POSE_A, 0)
        assert fuse(kept, [SOFA], away, 1)[0].removed == () and kept.has_object(0)


def round_trip(layer: ObjectLayer) -> ObjectLayer:
    """Through JSON and .npz, as the io module stores it."""
    import io

    state = layer.to_state()
    buffer = io.BytesIO()
    np.savez(buffer, **state.arrays)
    buffer.seek(0)
    with np.load(buffer) as arrays:
        loaded = {name: arrays[name] for name in arrays.files}
    return ObjectLayer.from_state(ObjectLayerState(loaded, json.loads(json.dumps(state.document))))


def test_state_round_trip_is_exact() -> None:
    layer, _ = duplicated_layer(max_points_per_detection=400)
    fuse(layer, [SOFA, LAMP, WALL_ART], POSE_B, 7)
    restored = round_trip(layer)
    assert restored == layer and restored is not layer and restored.config == layer.config
    assert repr(restored) == repr(layer)
    for index, obj in layer.objects.items():
        other = restored.get_object(index)
        np.testing.assert_array_equal(other.points, obj.points)
        np.testing.assert_array_equal(other.best_crop.pixels, obj.best_crop.pixels)
        assert (other.label, other.class_votes, other.frame_indices) == (obj.label, obj.class_votes, obj.frame_indices)
    assert (restored.visibility() != layer.visibility()).nnz == 0
    np.testing.assert_array_equal(restored.view_embedding(7, 0), layer.view_embedding(7, 0))
    # Both go on identically.
    for target in (layer, restored):
        fuse(target, [SOFA, TABLE], POSE_A, 8)
    assert restored == layer
    assert ObjectLayer() == round_trip(ObjectLayer()) and ObjectLayer() != layer


def test_bad_states_raise_format_errors() -> None:
    state = duplicated_layer()[0].to_state()
    arrays, document = dict(state.arrays), state.document
    with pytest.raises(FormatError, match="lacks"):
        ObjectLayer.from_state(ObjectLayerState({k: v for k, v in arrays.items() if k != "crop_pixels"}, document))
    with pytest.raises(FormatError, match="object_points"):
        ObjectLayer.from_state(ObjectLayerState({**arrays, "object_points": arrays["object_points"][:-1]}, document))
    with pytest.raises(FormatError, match="version"):
        ObjectLayer.from_state(ObjectLayerState(arrays, {**document, "version": 99}))
    with pytest.raises(FormatError, match="not an object-layer state"):
        ObjectLayer.from_state(ObjectLayerState(arrays, {**document, "colour": 1}))


def test_cleanup_denoises_objects() -> None:
    layer = ObjectLayer()
    fuse(layer, [SOFA], POSE_A, 0)
    state = layer.to_state()
    outliers = np.array([[3.0, 0.5, 1.0], [3.0, 0.51, 1.0], [3.01, 0.5, 1.0]], np.float32)
    arrays = dict(state.arrays)
    arrays["object_points"] = np.concatenate([arrays["object_points"], outliers])
    arrays["object_point_counts"] = arrays["object_point_counts"] + 3
    noisy = ObjectLayer.from_state(ObjectLayerState(arrays, state.document))
    assert len(noisy.get_object(0).points) == 1027
    result = noisy.cleanup(POSE_A.translation)
    assert result.denoised == (0,) and result.removed == () and result.merged == ()
    assert len(noisy.get_object(0).points) == 1024 and noisy == layer
    with pytest.raises(FormatError):
        noisy.cleanup([0.0, 0.0])


def test_bad_input_raises_format_errors() -> None:
    layer = ObjectLayer()
    observation, detections = frame([SOFA], POSE_A, 3)
    wrong_frame = Detection(4, detections[0].mask, detections[0].box_xyxy, "sofa", 0.9)
    with pytest.raises(FormatError, match="frame 4"):
        layer.update(observation, [wrong_frame])
    small_mask = Detection(3, np.ones((10, 10), np.bool_), (0, 0, 5, 5), "sofa", 0.9)
    with pytest.raises(FormatError, match="mask"):
        layer.update(observation, [small_mask])
    mask, box = detections[0].mask, detections[0].box_xyxy
    unnormalised = Detection(3, mask, box, "sofa", 0.9, embedding=np.ones(4, np.float32))
    with pytest.raises(FormatError, match="L2-normalised"):
        layer.update(observation, [unnormalised])
    layer.update(observation, detections)
    with pytest.raises(FormatError, match="already fused"):
        layer.update(observation, detections)
    other_observation, other = frame([SOFA], POSE_B, 5, {0: {"embedding": (1.0, 0.0, 0.0)}})
    with pytest.raises(FormatError, match="length 3"):
        layer.update(other_observation, other)
    assert layer.frame_indices == (3,)  # failed updates change nothing


def test_objects_are_read_only_views() -> None:
    layer = ObjectLayer()
    fuse(layer, [SOFA], POSE_A, 0)
    objects = layer.objects
    with pytest.raises(TypeError):
        objects[5] = objects[0]  # type: ignore[index]
    assert not objects[0].points.flags.writeable and not objects[0].embedding.flags.writeable
    matrix = layer.visibility()
    matrix[0, 0] = False
    assert layer.visibility()[0, 0]
    fuse(layer, [SOFA, LAMP], POSE_B, 1)
    assert sorted(objects) == [0, 1]  # the mapping is live


def test_fifteen_detections_are_tracked_over_six_frames() -> None:
    """The benchmark scene: 15 oracle detections covering 60% of a 320x240 frame, at both voxel sizes."""
    patches = grid_scene()
    frames = [frame(patches, camera_pose_from_yaw_pitch([0.02 * i, 0.01 * i, 1.0], yaw=0.01 * i), i) for i in range(6)]
    assert all(len(detections) == 15 for _, detections in frames)
    for voxel_size_m in (0.01, 0.025):
        layer = ObjectLayer(ObjectLayerConfig(voxel_size_m=voxel_size_m))
        for observation, detections in frames:
            update = layer.update(observation, detections)
        assert len(layer.objects) == 15 and update.matched == tuple(range(15))
