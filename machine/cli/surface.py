"""CLI command `machine surface`: build (or find) the impact surface of a bat x ball x mesh."""

from __future__ import annotations

import time
from pathlib import Path

import click

from solver.ball import load_ball
from solver.bat import load_bat
from solver.errors import ModelError

from ..plant.impactsurface import CACHE_ENV, describe, load_surface
from .common import console, emit_json, json_option, mesh_option


@click.command("surface")
@click.option("--bat", "bat_name", required=True, metavar="NAME|FILE", help="Bat.")
@click.option("--ball", "ball_name", required=True, metavar="NAME|FILE", help="Ball.")
@mesh_option()
@click.option("--workers", type=int, default=None,
              help="Solver processes [default: one per CPU].")
@click.option("--cache", "cache_dir", type=click.Path(file_okay=False, path_type=Path),
              metavar="DIR", help=f"Cache folder [default: ${CACHE_ENV}, else the user's "
                                  "cache dir, batrig/surfaces].")
@json_option()
def surface_command(bat_name: str, ball_name: str, mesh: str, workers: int | None,
                    cache_dir: Path | None, as_json: bool) -> None:
    """Pre-build the impact surface that `session --impact surface` and `machine run` use."""
    if workers is not None and workers < 1:
        raise ModelError(f"--workers {workers} is not allowed: use 1 or more")
    bat, ball = load_bat(bat_name), load_ball(ball_name)
    t0 = time.perf_counter()
    surface = load_surface(bat, ball, mesh, cache_dir, workers, progress=not as_json)
    info = describe(surface) | {"wall_s": time.perf_counter() - t0}
    if as_json:
        emit_json(info)
        return
    what = "loaded from the cache" if surface.source == "cache" else \
        f"built ({info['solves']} solves)"
    console().print(
        f"impact surface {bat.name} x {ball.name} x {mesh} {what} in {info['wall_s']:.1f} s: "
        f"{info['n_locations']} locations {info['locations_mm'][0]:g}-"
        f"{info['locations_mm'][1]:g} mm x {info['n_speeds']} approach speeds "
        f"{info['v_rel_mps'][0]:.0f}-{info['v_rel_mps'][1]:.0f} m/s\n{info['path']}")
