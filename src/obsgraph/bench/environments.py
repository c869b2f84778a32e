"""Factories of the :data:`~obsgraph.core.registry.ENVIRONMENTS` entries: environments from
keyword settings, the plain data of each environment's config.

They belong beside their environments (``envs/embedded/env.py``, ``envs/habitat.py``) and sit
here, the lowest tier that may import ``envs``, while that package is being changed elsewhere;
moving them is a change of two module paths in :mod:`obsgraph.core.registry`.
"""

from __future__ import annotations

from typing import Any

from obsgraph.core.config import config_from_dict
from obsgraph.envs.embedded.env import EmbeddedEnv, EmbeddedEnvConfig
from obsgraph.envs.embedded.house import House
from obsgraph.envs.habitat import HabitatConfig, HabitatEnv

__all__ = ["make_embedded_env", "make_habitat_env"]


def make_embedded_env(*, house: House, **config: Any) -> EmbeddedEnv:
    """The ``"embedded"`` entry: an :class:`~obsgraph.envs.embedded.env.EmbeddedEnv` in
    ``house``, ``config`` being :class:`~obsgraph.envs.embedded.env.EmbeddedEnvConfig`'s fields
    as plain data (nested mappings override the defaults they name).

    >>> from obsgraph.envs.embedded.house import generate_house
    >>> env = make_embedded_env(house=generate_house(0), rig={"width": 64, "height": 48}, render={"backend": "numpy"})
    >>> env.config.rig.width, env.config.rig.hfov_deg
    (64, 120.0)

    Raises:
        ConfigError: an unknown or bad config value.
    """
    return EmbeddedEnv(house, config_from_dict(EmbeddedEnvConfig, config))


def make_habitat_env(**config: Any) -> HabitatEnv:
    """The ``"habitat"`` entry: a :class:`~obsgraph.envs.habitat.HabitatEnv`, ``config`` being
    :class:`~obsgraph.envs.habitat.HabitatConfig`'s fields as plain data (``scene_dataset_root``
    and ``scene_id`` are required).

    Raises:
        ConfigError: an unknown or bad config value.
        BackendUnavailable: habitat-sim is not installed (the message says how to install it).
    """
    return HabitatEnv(config_from_dict(HabitatConfig, config))
