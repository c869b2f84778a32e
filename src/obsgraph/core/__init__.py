"""Tier 0: the vocabulary every other layer speaks (geometry, records, ids, errors, config)."""

from obsgraph.core.actions import Action, MoveTo, Stop
from obsgraph.core.config import config_from_dict, config_to_dict
from obsgraph.core.errors import (
    BackendUnavailable,
    ConfigError,
    FormatError,
    LLMError,
    LLMReplyError,
    LLMUnavailable,
    NavigationError,
    NodeNotFound,
    ObsGraphError,
    RenderError,
    TargetNotNavigable,
    TargetUnreachable,
)
from obsgraph.core.events import ListSink, NullSink, Sink
from obsgraph.core.geometry import (
    Intrinsics,
    Pose,
    backproject,
    base_pose,
    camera_pose_from_yaw_pitch,
    heading_of,
    is_base_pose,
    project,
    transform_points,
)
from obsgraph.core.ids import Layer, NodeId, object_id, room_id, view_id
from obsgraph.core.observation import Detection, Observation

__all__ = [
    "Action",
    "BackendUnavailable",
    "ConfigError",
    "Detection",
    "FormatError",
    "Intrinsics",
    "LLMError",
    "LLMReplyError",
    "LLMUnavailable",
    "Layer",
    "ListSink",
    "MoveTo",
    "NavigationError",
    "NodeId",
    "NodeNotFound",
    "NullSink",
    "ObsGraphError",
    "Observation",
    "Pose",
    "RenderError",
    "Sink",
    "Stop",
    "TargetNotNavigable",
    "TargetUnreachable",
    "backproject",
    "base_pose",
    "camera_pose_from_yaw_pitch",
    "heading_of",
    "is_base_pose",
    "config_from_dict",
    "config_to_dict",
    "object_id",
    "project",
    "room_id",
    "transform_points",
    "view_id",
]
