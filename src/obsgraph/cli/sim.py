"""``obsgraph sim``: generate, render and record embedded houses."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np
from PIL import Image

from obsgraph.core.config import config_from_dict
from obsgraph.envs.embedded.env import EmbeddedEnv, EmbeddedEnvConfig, RigConfig
from obsgraph.envs.embedded.house import HouseConfig, generate_house
from obsgraph.envs.embedded.plan import floor_plan
from obsgraph.envs.embedded.render import RenderConfig
from obsgraph.envs.embedded.tour import TourConfig, record_tour
from obsgraph.viz.frames import depth_to_rgb, ids_to_rgb
from obsgraph.viz.house_map import draw_house_top_down

__all__ = ["register"]


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``obsgraph sim house|render|record``."""
    sim = subparsers.add_parser("sim", help="the embedded world: generate, render and record houses")
    commands = sim.add_subparsers(dest="sim_command", metavar="SIM_COMMAND", required=True)

    house = commands.add_parser("house", help="generate a house and write it as JSON")
    _house_options(house)
    house.add_argument("--out", type=Path, required=True, help="output JSON file")
    house.set_defaults(handler=_cmd_house)

    render = commands.add_parser("render", help="render views, depth, instance ids and a top-down plan")
    _house_options(render)
    _render_options(render)
    render.add_argument("--views", type=int, default=6, help="number of views (default 6)")
    render.add_argument("--out", type=Path, required=True, help="output folder")
    render.set_defaults(handler=_cmd_render)

    record = commands.add_parser("record", help="record a scripted tour through every room")
    _house_options(record)
    _render_options(record)
    record.add_argument("--out", type=Path, required=True, help="output episode folder")
    record.add_argument("--overwrite", action="store_true", help="replace an existing episode")
    record.set_defaults(handler=_cmd_record)


def _house_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--seed", type=int, default=0, help="house seed (default 0)")
    parser.add_argument("--rooms", type=int, default=None, help="number of rooms (default: 4-10 from the seed)")
    parser.add_argument("--density", type=float, default=1.0, help="object density (default 1.0)")


def _render_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--width", type=int, default=320)
    parser.add_argument("--height", type=int, default=240)
    parser.add_argument("--hfov-deg", type=float, default=RigConfig().hfov_deg)
    parser.add_argument("--renderer", choices=["auto", "mujoco", "numpy"], default="auto")


def _house(args: argparse.Namespace):
    config = config_from_dict(HouseConfig, {"n_rooms": args.rooms, "object_density": args.density})
    return generate_house(args.seed, config)


def _env(args: argparse.Namespace, house) -> EmbeddedEnv:
    rig = RigConfig(width=args.width, height=args.height, hfov_deg=args.hfov_deg)
    return EmbeddedEnv(house, EmbeddedEnvConfig(rig=rig, render=RenderConfig(backend=args.renderer)))


def _cmd_house(args: argparse.Namespace) -> int:
    house = _house(args)
    house.save(args.out)
    print(f"house {args.seed}: {len(house.rooms)} rooms, {len(house.objects)} objects -> {args.out}")
    return 0


def _cmd_render(args: argparse.Namespace) -> int:
    house = _house(args)
    env = _env(args, house)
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
    print(f"wrote {len(poses)} views and top_down.png to {args.out}")
    return 0


def _cmd_record(args: argparse.Namespace) -> int:
    house = _house(args)
    with _env(args, house) as env:
        summary = record_tour(env, args.out, TourConfig(), overwrite=args.overwrite)
    print(
        f"recorded {summary.n_frames} frames over {summary.n_steps} steps, {summary.path_length_m:.1f} m, "
        f"{summary.rooms_visited}/{len(house.rooms)} rooms -> {args.out}"
    )
    return 0
