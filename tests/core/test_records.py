"""Node ids, observations, detections, strict configs and typed errors."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pytest

from obsgraph.core import (
    BackendUnavailable,
    ConfigError,
    Detection,
    FormatError,
    Intrinsics,
    Layer,
    NodeId,
    NodeNotFound,
    Observation,
    ObsGraphError,
    Pose,
    config_from_dict,
    config_to_dict,
    object_id,
    room_id,
    view_id,
)


def test_node_ids_print_and_parse() -> None:
    assert str(room_id(3)) == "R3" and str(view_id(12)) == "V12" and str(object_id(7)) == "O7"
    assert NodeId.parse(" V12 ") == NodeId(Layer.VIEW, 12)
    assert sorted([object_id(2), object_id(1)]) == [object_id(1), object_id(2)]
    with pytest.raises(FormatError):
        NodeId.parse("X1")
    with pytest.raises(ValueError):
        object_id(-1)


def test_errors_form_a_hierarchy() -> None:
    err = BackendUnavailable("open_clip", "perception")
    assert isinstance(err, ObsGraphError) and isinstance(err, ImportError)
    assert "pip install 'obsgraph[perception]'" in str(err)
    assert str(NodeNotFound("O9 is not in the graph")) == "O9 is not in the graph"


def _frame(h: int = 4, w: int = 6) -> Observation:
    return Observation(
        rgb=np.zeros((h, w, 3), np.uint8),
        depth=np.ones((h, w), np.float64),
        world_T_cam=Pose.identity(),
        intrinsics=Intrinsics.from_hfov(w, h, 90.0),
        instance_ids=np.zeros((h, w), np.int64),
    )


def test_observation_normalises_dtypes_and_checks_shapes() -> None:
    obs = _frame()
    assert obs.depth.dtype == np.float32 and obs.instance_ids is not None and obs.instance_ids.dtype == np.int32
    assert obs.has_instance_ids and obs.valid_depth.all()
    with pytest.raises(FormatError):
        Observation(np.zeros((4, 5, 3), np.uint8), np.ones((4, 6)), Pose.identity(), Intrinsics.from_hfov(6, 4, 90))


def test_detection_validates_box_and_reports_truncation() -> None:
    mask = np.zeros((4, 6), bool)
    mask[1:3, 0:2] = True
    det = Detection(0, mask, (0, 1, 2, 3), "chair", 0.9)
    assert det.area_px == 4 and det.touches_border
    with pytest.raises(FormatError):
        Detection(0, mask, (3, 1, 2, 3), "chair", 0.9)
    with pytest.raises(FormatError):
        Detection(0, mask, (0, 1, 2, 3), "chair", 1.5)


@dataclass(frozen=True)
class _Inner:
    radius_m: float = 0.5
    names: tuple[str, ...] = ("a",)


@dataclass(frozen=True)
class _Outer:
    steps: int = 3
    inner: _Inner = field(default_factory=_Inner)
    mode: str | None = None


def test_config_round_trip_and_strictness() -> None:
    cfg = config_from_dict(_Outer, {"steps": 5, "inner": {"radius_m": 1, "names": ["x", "y"]}})
    assert cfg == _Outer(5, _Inner(1.0, ("x", "y")))
    assert config_from_dict(_Outer, config_to_dict(cfg)) == cfg
    with pytest.raises(ConfigError, match="unknown key"):
        config_from_dict(_Outer, {"stpes": 5})
    with pytest.raises(ConfigError, match="inner.radius_m"):
        config_from_dict(_Outer, {"inner": {"radius_m": "far"}})
    with pytest.raises(ConfigError):
        config_from_dict(_Outer, {"steps": True})


@dataclass(frozen=True)
class _Holder:
    inner: _Inner = field(default_factory=lambda: _Inner(radius_m=2.0, names=("z",)))


def test_partial_nested_config_overrides_the_fields_own_default() -> None:
    assert config_from_dict(_Holder, {"inner": {"names": ["q"]}}) == _Holder(_Inner(2.0, ("q",)))


def test_backend_unavailable_can_name_its_own_install_steps() -> None:
    err = BackendUnavailable("habitat_sim", "habitat", "no module", install="build habitat-sim from source")
    assert "build habitat-sim from source" in str(err) and "pip install" not in str(err)


def test_a_frame_time_that_is_not_a_finite_number_is_refused_where_the_frame_enters() -> None:
    """A NaN time_s used to be caught only when the graph was saved, after the whole build."""
    import math

    import numpy as np
    import pytest

    from obsgraph.core import FormatError, Intrinsics, Observation, Pose

    k = Intrinsics.from_hfov(4, 3, 90.0)
    frame = dict(
        rgb=np.zeros((3, 4, 3), np.uint8), depth=np.ones((3, 4), np.float32), world_T_cam=Pose.identity(), intrinsics=k
    )
    assert Observation(**frame, time_s=np.float32(1.5)).time_s == 1.5
    for bad in (math.nan, math.inf, True, "1.0"):
        with pytest.raises(FormatError, match="time_s"):
            Observation(**frame, time_s=bad)
