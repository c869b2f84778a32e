"""The synthetic two-room scene of the graph builder's tests (test_builder.py, test_io.py).

A kitchen (x in [0, 4] m: stove, fridge, kettle) and a bedroom (x in [4.2, 8.2] m: bed, lamp,
wardrobe) split by a wall at x = 4.1 m; fronto-parallel patches (:mod:`helpers.patch_scene`)
rendered analytically for cameras looking along +x, one oracle detection (instance id, unit
embedding) per visible patch but the wall. The free-space map has the wall with a 0.8 m doorway,
so the default segmentation (doors up to 1 m) gives the two rooms.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from helpers.patch_scene import Patch, cast
from obsgraph.core import Detection, Intrinsics, Observation, camera_pose_from_yaw_pitch
from obsgraph.graph.builder import FreeSpaceMap, GraphBuilder, GraphBuilderConfig, GraphDelta, RoomQuery
from obsgraph.graph.objects import ObjectLayerConfig
from obsgraph.graph.rooms import RoomLayerConfig

ROOM_TYPES = ("kitchen", "bedroom")
#: Embedding directions: one per patch (the wall's is the last), and ``E[6]`` shared by none.
E = np.eye(8) + 0.05

STOVE = Patch(2.5, (0.3, 0.9), (0.3, 0.9), "stove", 1, tuple(E[0]))
FRIDGE = Patch(3.0, (-0.9, -0.3), (0.2, 1.6), "fridge", 2, tuple(E[1]))
KETTLE = Patch(2.0, (-0.1, 0.15), (1.0, 1.25), "kettle", 3, tuple(E[2]))
BED = Patch(6.5, (0.2, 1.0), (0.2, 0.7), "bed", 4, tuple(E[3]))
LAMP = Patch(6.0, (-0.6, -0.3), (0.9, 1.3), "lamp", 5, tuple(E[4]))
WARDROBE = Patch(7.2, (-1.2, -0.7), (0.2, 1.8), "wardrobe", 6, tuple(E[5]))
WALL = Patch(4.1, (-3.0, 3.0), (0.0, 2.7), "wall", 100, tuple(E[7]))
SCENE = (STOVE, FRIDGE, KETTLE, BED, LAMP, WARDROBE, WALL)
TRUE_ROOM = {1: "kitchen", 2: "kitchen", 3: "kitchen", 4: "bedroom", 5: "bedroom", 6: "bedroom"}

#: Frame index -> camera (position, yaw): frames 0, 1, 4 in the kitchen, 2, 3 and 6 in the bedroom,
#: 5 in the kitchen looking away (it sees nothing).
CAMERAS = {
    0: ([0.5, 0.0, 1.0], 0.0),
    1: ([0.7, 0.4, 1.0], -0.15),
    2: ([4.7, 0.0, 1.0], 0.0),
    3: ([4.9, -0.3, 1.1], 0.2),
    4: ([0.6, -0.4, 1.1], 0.15),
    5: ([0.5, 0.0, 1.0], math.pi),
    6: ([5.2, 0.5, 1.0], -0.3),
}


def unit(values: tuple[float, ...] | np.ndarray) -> np.ndarray:
    """``values`` scaled to unit length, float32."""
    vector = np.asarray(values, np.float32)
    return (vector / np.linalg.norm(vector)).astype(np.float32)


def free_space() -> FreeSpaceMap:
    """0.1 m cells, x in [0, 8.2], y in [-2, 2]: the wall at x in [4.0, 4.2] with a doorway at y in [-0.4, 0.4]."""
    free = np.ones((40, 82), bool)
    free[:, 40:42] = False
    free[16:24, 40:42] = True
    return FreeSpaceMap(free, (0.0, -2.0), 0.1)


@dataclass(frozen=True)
class Prediction:
    """A room prediction in the plain form the room layer reads."""

    type_probs: dict[str, float]
    object_likelihoods: dict[int, dict[str, float]]


@dataclass
class OracleRooms:
    """A room classifier from the true room of each instance: ``likelihood`` on it, the rest
    elsewhere; the view's type by the share of kitchen instances. Keeps the queries it was asked."""

    likelihood: float = 0.9
    queries: list[RoomQuery] = field(default_factory=list)

    def __call__(self, query: RoomQuery) -> Prediction:
        self.queries.append(query)
        likelihoods = {
            o: {t: self.likelihood if TRUE_ROOM[i] == t else 1.0 - self.likelihood for t in ROOM_TYPES}
            for o, i in query.instance_ids.items()
        }
        share = [TRUE_ROOM[i] for i in query.instance_ids.values()].count("kitchen") / max(len(query.instance_ids), 1)
        return Prediction({"kitchen": share, "bedroom": 1.0 - share}, likelihoods)


@dataclass(frozen=True)
class TwoRoomScene:
    """How a test file renders the scene.

    Attributes:
        intrinsics: the cameras' intrinsics.
        noisy_rgb: seeded random colours per frame (a lossy image store would show), else each
            patch's own colour.
        cleanup_every_frames: the object layer's cleanup period in :meth:`config` (0: never).
    """

    intrinsics: Intrinsics
    noisy_rgb: bool = False
    cleanup_every_frames: int = 0

    def render(
        self, frame_index: int, *, with_embeddings: bool = True, twist: float = 0.0, id_offset: int = 0
    ) -> tuple[Observation, list[Detection]]:
        """The frame's observation (instance ids offset by ``id_offset``) and its detections;
        ``twist`` mixes the shared direction ``E[6]`` into every embedding (``twist = 1``: cosine
        0.74 to the untwisted)."""
        pose = camera_pose_from_yaw_pitch(*CAMERAS[frame_index])
        depth, visible = cast(SCENE, pose, self.intrinsics)
        if self.noisy_rgb:
            rgb = np.random.default_rng(frame_index).integers(0, 256, (*depth.shape, 3), dtype=np.uint8)
        else:
            rgb = np.zeros((*depth.shape, 3), np.uint8)
        ids = np.zeros(depth.shape, np.int32)
        detections = []
        for index, patch in enumerate(SCENE):
            mask = visible == index
            if not mask.any():
                continue
            if not self.noisy_rgb:
                rgb[mask] = (np.asarray(patch.embedding[:3]) * 200 + 30).astype(np.uint8)
            ids[mask] = patch.instance_id + id_offset
            rows, cols = np.nonzero(mask)
            if patch.label != "wall":
                detections.append(
                    Detection(
                        frame_index,
                        mask,
                        (int(cols.min()), int(rows.min()), int(cols.max()) + 1, int(rows.max()) + 1),
                        patch.label,
                        0.9,
                        instance_id=patch.instance_id,
                        embedding=unit(np.asarray(patch.embedding) + twist * E[6]) if with_embeddings else None,
                    )
                )
        observation = Observation(
            rgb, depth, pose, self.intrinsics, time_s=0.5 * frame_index, frame_index=frame_index, instance_ids=ids
        )
        return observation, detections

    def config(self, **overrides: object) -> GraphBuilderConfig:
        """A builder config for the scene (2 cm voxels, the two room types), with ``overrides``."""
        fields: dict[str, object] = dict(
            objects=ObjectLayerConfig(
                voxel_size_m=0.02, overlap_radius_m=0.05, cleanup_every_frames=self.cleanup_every_frames
            ),
            rooms=RoomLayerConfig(room_types=ROOM_TYPES),
        )
        fields.update(overrides)
        return GraphBuilderConfig(**fields)

    def feed(self, builder: GraphBuilder, frames: tuple[int, ...], **render_options: object) -> GraphDelta:
        """Render ``frames`` (with ``render_options``) and give them to ``builder`` in one update."""
        rendered = [self.render(f, **render_options) for f in frames]
        return builder.update([o for o, _ in rendered], [d for _, d in rendered], free_space=free_space())
