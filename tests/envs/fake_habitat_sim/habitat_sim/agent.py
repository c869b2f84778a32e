"""Fake ``habitat_sim.agent``: agent configuration and state, and an agent carrying camera sensors.

Habitat conventions: world y up; an agent looks along its -z axis; a sensor sits at
``spec.position`` in the agent frame, rotated by ``spec.orientation`` (Euler x, y, z in radians,
composed as R_z R_y R_x), and its camera has OpenGL axes (x right, y up, z backward).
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


class Agent:
    """An agent whose sensors follow its base (position and rotation)."""

    def __init__(self, agent_config: AgentConfiguration, state: AgentState | None = None) -> None:
        self.agent_config = agent_config
        self._position = np.zeros(3)
        self._rotation = Rotation.identity()
        self.set_state_calls = 0
        if state is not None:
            self.set_state(state)

    def set_state(self, state: AgentState, reset_sensors: bool = True, infer_sensor_states: bool = True,
                  is_initial: bool = False) -> None:
        position = np.asarray(state.position, dtype=np.float64)
        if position.shape != (3,) or not np.isfinite(position).all():
            raise ValueError(f"agent position must be a finite 3-vector, got {state.position!r}")
        self._position = position
        self._rotation = _to_rotation(state.rotation)
        self.set_state_calls += 1

    def sensor_rotation(self, spec: Any) -> Rotation:
        ox, oy, oz = (float(v) for v in spec.orientation)
        return self._rotation * Rotation.from_euler("ZYX", [oz, oy, ox])

    def sensor_position(self, spec: Any) -> np.ndarray:
        return self._position + self._rotation.apply(np.asarray(spec.position, dtype=np.float64))

    def get_state(self) -> AgentState:
        sensor_states = {
            spec.uuid: SixDOFPose(self.sensor_position(spec), _to_quaternion(self.sensor_rotation(spec)))
            for spec in self.agent_config.sensor_specifications
        }
        return AgentState(self._position.copy(), _to_quaternion(self._rotation), sensor_states)
