"""CLI command `session`: a test session on the emulated machine, logged to MCAP."""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import click
from rich.progress import Progress
from rich.table import Table

from plc.errors import PlcConfigError
from solver.ball import load_ball
from solver.bat import load_bat
from solver.batimpact import GRIP_END_M
from solver.errors import ModelError

from .calibrate import calibrate, plc_config
from .cli_common import MPH_PER_MPS, console, emit_json
from .config import load_machine
from .faults import parse_fault
from .grid import parse_grid
from .impactprovider import KINDS, impact_solver
from .protocols import certify, sweep
from .session import Session, ShotOutcome
from .sessionlog import open_session_log, plot_hit_speeds

DEFAULT_LOCATIONS = "600:750:50"


def check_request(machine: Any, bat: Any, cfg: Any, swing: float, pitch: float,
                  locations: tuple[float, ...]) -> None:
    """One clear line for a session the machine cannot run (before any log is opened)."""
    if not swing >= 0 or not pitch > 0:
        raise ModelError(f"swing speed {swing:g} m/s must be >= 0 and pitch speed {pitch:g} "
                         "m/s must be > 0")
    lo_s = cfg.swing[0].swing_speed_mps
    hi_s = cfg.swing[-1].swing_speed_mps
    if swing and not lo_s <= swing <= hi_s:
        raise ModelError(
            f"swing speed {swing:g} m/s is outside what the drive gives this bat at its "
            f"supply pressure (0 to {cfg.max_pressure_bar:g} bar): {lo_s:.1f} to {hi_s:.1f} "
            "m/s (or 0 for the stationary bat)")
    lo_p, hi_p = cfg.pitch[0].pitch_speed_mps, cfg.pitch[-1].pitch_speed_mps
    if not lo_p <= pitch <= hi_p:
        raise ModelError(f"pitch speed {pitch:g} m/s is outside what the pitching machine "
                         f"reaches: {lo_p:.1f} to {hi_p:.1f} m/s")
    pos = machine.positioner
    lo = max(GRIP_END_M, pos.min_m) * 1e3
    hi = min(bat.length_m, pos.max_m) * 1e3
    for loc in locations:
        if not lo <= loc <= hi:
            raise ModelError(f"location {loc:g} mm is off what can be aimed at on this bat: "
                             f"{lo:g} to {hi:g} mm from the knob")


@click.command("session")
@click.option("--bat", "bat_name", required=True, metavar="NAME|FILE", help="Bat.")
@click.option("--ball", "ball_name", required=True, metavar="NAME|FILE", help="Ball.")
@click.option("--machine", "machine_name", default="default", show_default=True,
              metavar="NAME|FILE", help="Machine.")
@click.option("--swing-speed", type=float, required=True, metavar="MPS",
              help="Swing speed 150 mm from the barrel end (0: stationary bat).")
@click.option("--pitch-speed", type=float, required=True, metavar="MPS", help="Pitch speed.")
@click.option("--protocol", type=click.Choice(["sweep", "certify"]), default="sweep",
              show_default=True, help="Location sweep, or ASTM F2219-style BBCOR.")
@click.option("--locations", default=DEFAULT_LOCATIONS, show_default=True,
              help="START:STOP:STEP or a comma list, mm from the knob.")
@click.option("--shots-per-location", type=click.IntRange(1, 100), default=1,
              show_default=True)
@click.option("--hits", type=click.IntRange(1, 100), default=6, show_default=True,
              help="certify: valid hits at the BBCOR location.")
@click.option("--bbcor-limit", type=float, default=0.500, show_default=True)
@click.option("--bat-id", default="", help="The bat's identity for the log.")
@click.option("--ball-lot", default="", help="The ball lot for the log.")
@click.option("--seed", type=int, default=0, show_default=True)
@click.option("--mesh", type=click.Choice(["coarse", "default", "fine"]), default="coarse",
              show_default=True, help="Ball mesh of the impact solver.")
@click.option("--impact", "impact_kind", type=click.Choice(KINDS), default="direct",
              show_default=True,
              help="Who answers each contact: the FE solver (exact), or its response surface "
                   "(built once per bat, ball and mesh; see `machine surface`).")
@click.option("--log", "log_dir", type=click.Path(file_okay=False, path_type=Path),
              default=Path("logs"), show_default=True, help="Folder for the MCAP log.")
@click.option("--fault", "faults", multiple=True, metavar="KIND[:TARGET][@T[-T2]][=RATE]",
              help="Inject a fault (repeatable): loss, silent, stuck, chatter, frozen, range, "
                   "estop, guard, supply, jam, hardstop.")
@click.option("--reload-feed/--no-reload-feed", default=True, show_default=True,
              help="The operator refills an empty ball magazine before the next shot "
                   "(off: the PLC meets the empty feed, NO_BALL).")
@click.option("--plot", is_flag=True, help="Also write a PNG of hit speed vs location.")
@click.option("--json", "as_json", is_flag=True, help="Print JSON instead of a table.")
def session_command(bat_name: str, ball_name: str, machine_name: str, swing_speed: float,
                    pitch_speed: float, protocol: str, locations: str, shots_per_location: int,
                    hits: int, bbcor_limit: float, bat_id: str, ball_lot: str, seed: int,
                    mesh: str, log_dir: Path, plot: bool, as_json: bool,
                    faults: tuple[str, ...] = (), reload_feed: bool = True,
                    impact_kind: str = "direct") -> None:
    """Run a test session on the emulated machine and log it to MCAP."""
    machine = load_machine(machine_name)
    bat = load_bat(bat_name)
    ball = load_ball(ball_name)
    grid = parse_grid(locations, "--locations")
    cal = calibrate(machine, bat)
    try:
        cfg = plc_config(cal, machine, bat)
    except PlcConfigError as exc:
        raise ModelError(str(exc)) from exc
    check_request(machine, bat, cfg, swing_speed, pitch_speed, grid)
    injected = [parse_fault(f) for f in faults]
    meta = {"bat": bat.name, "ball": ball.name, "machine": machine.name, "bat_id": bat_id,
            "ball_lot": ball_lot, "seed": str(seed), "protocol": protocol,
            "swing_speed_mps": f"{swing_speed:g}", "pitch_speed_mps": f"{pitch_speed:g}",
            "locations_mm": ",".join(f"{x:g}" for x in grid), "mesh": mesh,
            "faults": ";".join(faults), "reload_feed": str(reload_feed).lower()}
    if impact_kind != "direct":  # a direct session's log stays as it always was
        meta["impact"] = impact_kind
    provider = impact_solver(impact_kind, bat, ball, mesh, progress=not as_json)
    log = open_session_log(log_dir, meta, bat, ball, machine, cfg)
    shots: list[ShotOutcome] = []
    summary: dict[str, Any] = {}
    wall0 = time.perf_counter()
    with log, Session(machine, bat, ball, cfg, seed=seed, mesh=mesh,
                      on_frame=log.can_frame, faults=injected, reload_feed=reload_feed,
                      impact=provider) as s:
        log.attach_session(s)
        total = len(grid) * (shots_per_location if protocol == "sweep" else 1)
        total += hits if protocol == "certify" else 0
        with Progress(console=console(), transient=True, disable=as_json) as bar:
            task = bar.add_task("shots", total=total)

            def done(o: ShotOutcome) -> None:
                log.shot(s, o)
                bar.update(task, advance=1,
                           description=f"shot {o.shot_id} at {o.plan.location_mm:g} mm")

            if protocol == "sweep":
                shots = sweep(s, list(grid), shots_per_location, swing_speed, pitch_speed, done)
                valid = [o.as_dict() for o in shots if o.as_dict()["valid"]]
                summary = {"protocol": "sweep", "shots": len(shots), "valid": len(valid),
                           "balls_used": s.host.balls_used}
            else:
                shots, summary = certify(s, list(grid), hits, swing_speed, pitch_speed,
                                         bbcor_limit, done)
        sim_s = s.t_ns * 1e-9
        wall = time.perf_counter() - wall0
        result = {
            "log_path": str(log.path),
            "real_time_factor": sim_s / wall if wall > 0 else None,
            "simulated_s": sim_s,
            "wall_s": wall,
            "bus_load": s.rig.load.load,
            "impact": {"kind": provider.kind, "fallbacks": provider.fallbacks},
            "time_s": s.timers.as_dict(),
            "summary": summary,
            "shots": [o.as_dict() for o in shots],
        }
        log.summary(s, result)
    png = plot_hit_speeds(log.path, result["shots"]) if plot else None
    if png is not None:
        result["plot_path"] = str(png)
    if as_json:
        emit_json(json.loads(json.dumps(result, default=float)))
        return
    _print(result)


def _print(result: dict[str, Any]) -> None:
    con = console()
    table = Table(title="Shots (measured by the machine; true hit speed from the solver)")
    for col in ("shot", "aim mm", "meas. mm", "swing m/s", "pitch m/s", "hit m/s", "hit mph",
                "true hit m/s", "timing ms", "valid"):
        table.add_column(col, justify="right")
    for s in result["shots"]:
        def f(v: Any, fmt: str) -> str:
            return "-" if v is None else format(v, fmt)

        table.add_row(
            str(s["shot"]), f(s["location_mm"], ".0f"), f(s["measured_location_mm"], ".0f"),
            f(s["swing_speed_mps"], ".2f"), f(s["pitch_speed_mps"], ".2f"),
            f(s["hit_speed_mps"], ".2f"),
            f(None if s["hit_speed_mps"] is None else s["hit_speed_mps"] * MPH_PER_MPS, ".1f"),
            f(s["true_hit_speed_mps"], ".2f"), f(s["timing_error_ms"], "+.2f"),
            "yes" if s["valid"] else s["reason"],
        )
    con.print(table)
    summ = result["summary"]
    con.print("summary: " + json.dumps(summ, default=float))
    con.print(f"real-time factor {result['real_time_factor']:.1f} "
              f"({result['simulated_s']:.1f} s simulated in {result['wall_s']:.1f} s), "
              f"bus load {100 * result['bus_load']:.1f} %")
    con.print(f"log: {result['log_path']}")
    if "plot_path" in result:
        con.print(f"plot: {result['plot_path']}")
