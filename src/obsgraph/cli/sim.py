"""``obsgraph sim``: generate, render and record embedded houses."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np
from PIL import Image

from obsgraph import __version__
from obsgraph.bench.demo import DEMO_ROOMS
from obsgraph.cli.options import add_config_option, naming_flags
from obsgraph.core.config import config_from_dict, config_to_dict
from obsgraph.envs.embedded.env import EmbeddedEnv, EmbeddedEnvConfig, RigConfig
from obsgraph.envs.embedded.house import House, HouseConfig, generate_house
from obsgraph.envs.embedded.plan import floor_plan
from obsgraph.envs.embedded.render import RenderConfig
from obsgraph.envs.embedded.tour import TourConfig, record_tour
from obsgraph.viz.frames import depth_to_rgb, ids_to_rgb
from obsgraph.viz.house_map import draw_house_top_down

__all__ = ["HOUSE_FLAGS", "RENDER_FILE", "register"]

#: What ``sim render`` writes beside its pictures: the settings it rendered with.
RENDER_FILE = "render.json"

#: The flags of the house and camera settings, by the config field each sets (for errors).
HOUSE_FLAGS: dict[str, str] = {
    "n_rooms": "--rooms",
    "object_density": "--density",
    "hfov_deg": "--hfov-deg",
    "RigConfig.width": "--width",
    "RigConfig.height": "--height",
    "overwrite=True": "--overwrite",
    " or None": "",
}


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``obsgraph sim house|render|record``."""
    sim = subparsers.add_parser("sim", help="the embedded world: generate, render and record houses")
    commands = sim.add_subparsers(dest="sim_command", metavar="SIM_COMMAND", required=True)

    house = commands.add_parser("house", help="generate a house and write it as JSON")
    _house_options(house)
    house.add_argument("--out", type=Path, required=True, metavar="HOUSE.json", help="output JSON file")
    add_config_option(house)
    house.set_defaults(handler=_cmd_house)

    render = commands.add_parser("render", help="render views, depth, instance ids and a top-down plan")
    _house_options(render)
    _render_options(render)
    render.add_argument(
        "--views",
        type=int,
        metavar="N",
        default=6,
        help="number of views, one from a point inside each room in turn (default %(default)s)",
    )
    render.add_argument(
        "--out",
        type=Path,
        required=True,
        metavar="DIR",
        help=f"output folder (pictures and {RENDER_FILE}, the settings)",
    )
    add_config_option(render)
    render.set_defaults(handler=_cmd_render)

    record = commands.add_parser("record", help="record a scripted tour through every room")
    _house_options(record)
    _render_options(record)
    record.add_argument("--out", type=Path, required=True, metavar="EPISODE_DIR", help="output episode folder")
    record.add_argument("--overwrite", action="store_true", help="replace an existing episode")
    add_config_option(record)
    record.set_defaults(handler=_cmd_record)


def _house_options(parser: argparse.ArgumentParser) -> None:
    low, high = HouseConfig().n_rooms_range
    parser.add_argument("--seed", type=int, metavar="S", default=0, help="house seed (default %(default)s)")
    parser.add_argument(
        "--rooms",
        type=int,
        metavar="N",
        default=None,
        help=f"number of rooms (default: drawn from the seed, {low} to {high}; obsgraph demo fixes "
        f"{DEMO_ROOMS}, so demo --seed S is the house of sim --seed S --rooms {DEMO_ROOMS})",
    )
    parser.add_argument(
        "--density",
        type=float,
        metavar="X",
        default=HouseConfig().object_density,
        help="scales the objects per room (default %(default)s)",
    )


def _render_options(parser: argparse.ArgumentParser) -> None:
    rig = RigConfig()
    parser.add_argument(
        "--width", type=int, metavar="PX", default=rig.width, help="image width in pixels (default %(default)s)"
    )
    parser.add_argument(
        "--height", type=int, metavar="PX", default=rig.height, help="image height in pixels (default %(default)s)"
    )
    parser.add_argument(
        "--hfov-deg",
        type=float,
        metavar="DEG",
        default=rig.hfov_deg,
        help="horizontal field of view in degrees (default %(default)s)",
    )
    parser.add_argument(
        "--renderer",
        choices=["auto", "mujoco", "numpy"],
        default=RenderConfig().backend,
        help="auto: MuJoCo through EGL, else the numpy ray caster; mujoco; numpy (default %(default)s)",
    )


def _house(args: argparse.Namespace) -> House:
    with naming_flags(HOUSE_FLAGS):
        config = config_from_dict(HouseConfig, {"n_rooms": args.rooms, "object_density": args.density})
    return generate_house(args.seed, config)


def _env_config(args: argparse.Namespace) -> EmbeddedEnvConfig:
    with naming_flags(HOUSE_FLAGS):
        rig = RigConfig(width=args.width, height=args.height, hfov_deg=args.hfov_deg)
        return EmbeddedEnvConfig(rig=rig, render=RenderConfig(backend=args.renderer))


def _cmd_house(args: argparse.Namespace) -> int:
    house = _house(args)
    house.save(args.out)
    print(f"house {args.seed}: {len(house.rooms)} rooms, {len(house.objects)} objects -> {args.out}")
    return 0


def _cmd_render(args: argparse.Namespace) -> int:
    config = _env_config(args)
    house = _house(args)
    env = EmbeddedEnv(house, config)
    args.out.mkdir(parents=True, exist_ok=True)
    with env:
        poses = []
        for i, room in enumerate(house.rooms[: max(1, args.views)]):
            centre = np.asarray(room.interior_point_xy, dtype=np.float64)  # inside an L-shaped room too
            xy = env.nav.snap_to_largest_component(centre)
            yaw = 2.0 * math.pi * i / max(1, args.views)
            obs = env.render_view(xy, yaw)
            poses.append(obs.world_T_cam)
            stem = f"view{i:02d}-{room.name.replace(' ', '_')}"
            Image.fromarray(obs.rgb).save(args.out / f"{stem}-rgb.png")
            Image.fromarray(depth_to_rgb(obs.depth)).save(args.out / f"{stem}-depth.png")
            assert obs.instance_ids is not None  # the embedded renderer always gives ids
            Image.fromarray(ids_to_rgb(obs.instance_ids)).save(args.out / f"{stem}-ids.png")
            print(f"{stem}: camera at ({xy[0]:.2f}, {xy[1]:.2f}) m, yaw {math.degrees(yaw):.0f} deg")
    draw_house_top_down(floor_plan(house), camera_poses=poses).save(args.out / "top_down.png")
    settings = {
        "format": "obsgraph-sim-render",
        "version": 1,
        "created_by": f"obsgraph {__version__}",
        "seed": args.seed,
        "house": config_to_dict(house.config),
        "env": config_to_dict(config),
        "views": len(poses),
    }
    (args.out / RENDER_FILE).write_text(json.dumps(settings, indent=1))
    print(f"wrote {len(poses)} views, top_down.png and {RENDER_FILE} to {args.out}")
    return 0


def _cmd_record(args: argparse.Namespace) -> int:
    config = _env_config(args)
    house = _house(args)
    with EmbeddedEnv(house, config) as env, naming_flags(HOUSE_FLAGS):
        summary = record_tour(env, args.out, TourConfig(), overwrite=args.overwrite)
    print(
        f"recorded {summary.n_frames} frames over {summary.n_steps} steps, {summary.path_length_m:.1f} m, "
        f"{summary.rooms_visited}/{len(house.rooms)} rooms -> {args.out}"
    )
    return 0
