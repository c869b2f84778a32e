"""Fake ``habitat_sim.agent``: agent configuration and state, and an agent carrying camera sensors.

Habitat conventions: world y up; an agent looks along its -z axis; a sensor sits at
``spec.position`` in the agent frame, rotated by ``spec.orientation`` (Euler x, y, z in radians,
composed as R_z R_y R_x), and its camera has OpenGL axes (x right, y up, z backward).

As in habitat-sim, ``Agent.set_state(state, reset_sensors, infer_sensor_states)`` moves the body,
returns every sensor to its spec's offset when ``reset_sensors``, and, when not
``infer_sensor_states``, places each sensor named in ``state.sensor_states`` at the given world
pose (kept as an offset from the new body pose, so it rides along until sensors are reset).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation


@dataclass
class Quaternion:
    """The numpy-quaternion interface habitat-sim returns rotations in: ``w, x, y, z`` attributes."""

    w: float
    x: float
    y: float
    z: float


def _to_rotation(rotation: Any) -> Rotation:
    if isinstance(rotation, Quaternion):
        return Rotation.from_quat([rotation.x, rotation.y, rotation.z, rotation.w])
    coeffs = np.asarray(rotation, dtype=np.float64)  # habitat's quat_from_coeffs order: x, y, z, w
    if coeffs.shape != (4,) or not np.isclose(np.linalg.norm(coeffs), 1.0, atol=1e-5):
        raise ValueError(f"rotation must be a unit quaternion [x, y, z, w], got {rotation!r}")
    return Rotation.from_quat(coeffs)


def _to_quaternion(rotation: Rotation) -> Quaternion:
    x, y, z, w = rotation.as_quat()
    return Quaternion(float(w), float(x), float(y), float(z))


@dataclass
class SixDOFPose:
    position: np.ndarray = field(default_factory=lambda: np.zeros(3))
    rotation: Any = field(default_factory=lambda: Quaternion(1.0, 0.0, 0.0, 0.0))


@dataclass
class AgentState:
    position: np.ndarray = field(default_factory=lambda: np.zeros(3))
    rotation: Any = field(default_factory=lambda: Quaternion(1.0, 0.0, 0.0, 0.0))
    sensor_states: dict[str, SixDOFPose] = field(default_factory=dict)


@dataclass
class AgentConfiguration:
    height: float = 1.5
    radius: float = 0.1
    sensor_specifications: list[Any] = field(default_factory=list)


def _to_position(position: Any, what: str) -> np.ndarray:
    point = np.asarray(position, dtype=np.float64)
    if point.shape != (3,) or not np.isfinite(point).all():
        raise ValueError(f"{what} position must be a finite 3-vector, got {position!r}")
    return point


class Agent:
    """An agent whose sensors follow its base (position and rotation).

    A sensor sits at its spec's offset from the body, unless :meth:`set_state` was given its pose
    (``infer_sensor_states=False``): then at that pose's offset from the body, until sensors are
    reset (``reset_sensors=True``, the default of every :meth:`set_state`).
    """

    def __init__(self, agent_config: AgentConfiguration, state: AgentState | None = None) -> None:
        self.agent_config = agent_config
        self._position = np.zeros(3)
        self._rotation = Rotation.identity()
        #: Sensors placed explicitly: uuid -> (position, rotation) in the body frame.
        self._sensor_offsets: dict[str, tuple[np.ndarray, Rotation]] = {}
        self.set_state_calls = 0
        self.initial_state: AgentState | None = None
        if state is not None:
            self.set_state(state, is_initial=True)

    def set_state(
        self, state: AgentState, reset_sensors: bool = True, infer_sensor_states: bool = True, is_initial: bool = False
    ) -> None:
        """Move the body to ``state``; with ``infer_sensor_states=False`` also place each sensor of
        ``state.sensor_states`` (uuid -> :class:`SixDOFPose`, world Habitat coordinates, rotation a
        :class:`Quaternion` or ``[x, y, z, w]``) at its given pose. ``reset_sensors`` first returns
        every sensor to its spec's offset."""
        position = _to_position(state.position, "agent")
        rotation = _to_rotation(state.rotation)
        offsets = {} if reset_sensors else dict(self._sensor_offsets)
        if not infer_sensor_states:
            known = {spec.uuid for spec in self.agent_config.sensor_specifications}
            for uuid, pose in state.sensor_states.items():
                if uuid not in known:
                    raise KeyError(f"the agent has no sensor {uuid!r} (it has {sorted(known)})")
                sensor_position = _to_position(pose.position, f"sensor {uuid!r}")
                offsets[uuid] = (
                    rotation.inv().apply(sensor_position - position),
                    rotation.inv() * _to_rotation(pose.rotation),
                )
        self._position, self._rotation, self._sensor_offsets = position, rotation, offsets
        if is_initial:
            self.initial_state = state
        self.set_state_calls += 1

    def _sensor_offset(self, spec: Any) -> tuple[np.ndarray, Rotation]:
        """The sensor's position and rotation in the body frame."""
        placed = self._sensor_offsets.get(spec.uuid)
        if placed is not None:
            return placed
        ox, oy, oz = (float(v) for v in spec.orientation)
        return np.asarray(spec.position, dtype=np.float64), Rotation.from_euler("ZYX", [oz, oy, ox])

    def sensor_rotation(self, spec: Any) -> Rotation:
        """The sensor's rotation in the world (Habitat frame, OpenGL camera axes)."""
        return self._rotation * self._sensor_offset(spec)[1]

    def sensor_position(self, spec: Any) -> np.ndarray:
        """The sensor's position in the world (Habitat frame)."""
        return self._position + self._rotation.apply(self._sensor_offset(spec)[0])

    def get_state(self) -> AgentState:
        sensor_states = {
            spec.uuid: SixDOFPose(self.sensor_position(spec), _to_quaternion(self.sensor_rotation(spec)))
            for spec in self.agent_config.sensor_specifications
        }
        return AgentState(self._position.copy(), _to_quaternion(self._rotation), sensor_states)
