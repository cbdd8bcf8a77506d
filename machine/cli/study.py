"""`batrig study NAME --out DIR`: the paper's figures and tables as sweeps, data, plots, report."""

from __future__ import annotations

import math
import os
import time
from pathlib import Path
from typing import Any

import click
from rich.console import Console
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TaskID,
    TextColumn,
    TimeElapsedColumn,
)
from rich.table import Table

from solver.bat import load_bat
from solver.errors import ModelError
from solver.grip import grip_of

from ..studies import NAMES
from ..studies.errors import StudyError
from ..studies.grid import HITTING_SURFACE_MM, parse_locations, parse_walls
from ..studies.settings import StudySettings
from .common import console, emit_json, json_option, mesh_option
from .inputs import LOCATION_MM, SWING_SPEED


class _Bar:
    """A runner Progress drawn as one rich task, added when the study first has points."""

    def __init__(self, progress: Progress | None, name: str) -> None:
        self._progress = progress
        self._name = name
        self._task: TaskID | None = None

    def add(self, points: int) -> None:
        if self._progress is None:
            return
        if self._task is None:
            self._task = self._progress.add_task(self._name, total=points)
            return
        total = self._progress.tasks[self._task].total or 0
        self._progress.update(self._task, total=total + points)

    def advance(self, points: int) -> None:
        if self._progress is not None and self._task is not None:
            self._progress.advance(self._task, points)


def _given_settings(options: dict[str, Any]) -> dict[str, Any]:
    """Settings fields from the options the user gave (None: not given)."""
    fields: dict[str, Any] = {}
    if options["--pitch-speed"] is not None:
        fields["pitch_speed_m_s"] = options["--pitch-speed"]
    if options["--swing-speed"] is not None:
        fields["swing_speed_m_s"] = options["--swing-speed"]
    if options["--locations"] is not None:
        fields["locations_mm"] = parse_locations(options["--locations"])
    if options["--location"] is not None:
        x = options["--location"]
        lo, hi = HITTING_SURFACE_MM
        if not (math.isfinite(x) and lo <= x < hi):
            raise StudyError(f"--location {x:g} mm is off the hitting surface: use {lo:g} to "
                             f"{hi:g} mm from the knob")
        fields["location_mm"] = x
    if options["--walls"] is not None:
        fields["walls_mm"] = parse_walls(options["--walls"])
    if options["--mesh"] is not None:
        fields["mesh"] = options["--mesh"]
    if options["--bat"] is not None:
        fields["bats"] = tuple(load_bat(b) for b in options["--bat"])
    if options["--grip-damping"] is not None and options["--grip-stiffness"] is None:
        raise StudyError("--grip-damping needs --grip-stiffness (the grips' spring)")
    if options["--grip-stiffness"] is not None:
        try:
            fields["grip"] = grip_of(options["--grip-stiffness"], options["--grip-damping"] or 0.0)
        except ModelError as exc:
            raise StudyError(str(exc)) from None
    if options["--reaction-cutoff"] is not None:
        fields["reaction_cutoff_hz"] = options["--reaction-cutoff"]
    return fields


def _settings_text(settings: StudySettings) -> dict[str, str]:
    """The run's settings in words, for the report's header."""
    locs = settings.locations_mm
    return {
        "pitch speed": f"{settings.pitch_speed_m_s:g} m/s (where the paper states none)",
        "swing speed (figs 7, 8, 11, 12)": f"{settings.swing_speed_m_s:g} m/s",
        "locations": f"{locs[0]:g} to {locs[-1]:g} mm ({len(locs)} points)",
        "figs 9-10": f"at {settings.location_mm:g} mm, walls "
                     + ", ".join(f"{w:g}" for w in settings.walls_mm) + " mm",
        "mesh": settings.mesh,
        "pivot (fig12's grips, durability)": (
            "fig12: cited rubber grips; durability: rigid pin" if settings.grip is None else
            f"grips {settings.grip.stiffness_N_m / 1e6:g} MN/m, "
            f"{settings.grip.damping_N_s_m:g} N s/m"),
        "pivot reaction filter": f"2nd-order Butterworth, zero phase, "
                                 f"{settings.reaction_cutoff_hz:g} Hz",
    }


def _run_text(info: dict[str, Any]) -> str:
    """What the runner did, in one line."""
    return (f"{info['computed']} points computed on {info['backend']} in "
            f"{info['compute_s']:.1f} s, {info['from_cache']} from the cache ({info['cache']}), "
            f"{info['reused']} shared "
            f"between studies; {info['wall_s']:.1f} s in all")


def _print_study(con: Console, result: Any, files: dict[str, Path]) -> None:
    con.print(f"[bold]{result.name}[/bold]: {result.title}")
    table = Table(show_lines=False)
    for col in ("the paper's statement (criterion)", "paper", "batrig", "difference", "ok"):
        table.add_column(col, overflow="fold")
    marks = {True: "yes", False: "[red]NO[/red]", None: "n/a"}
    for c in result.checks:
        table.add_row(c.what, c.paper, c.batrig, c.difference, marks[c.reproduced])
    con.print(table)
    for note in result.notes:
        con.print(f"  note: {note}")
    con.print("  wrote " + ", ".join(str(p) for p in files.values()))


@click.command()
@click.argument("name", type=click.Choice([*NAMES, "all"]), metavar="NAME")
@click.option("--out", "out_dir", required=True, type=click.Path(path_type=Path), metavar="DIR",
              help="Folder for NAME.csv, NAME.json, NAME.png (and report.md/.html for 'all').")
@json_option()
@click.option("--workers", type=int, default=None, metavar="N",
              help="Local worker processes [default: the machine's cores].")
@click.option("--scheduler", metavar="ADDRESS",
              help="Run the sweeps on this Dask scheduler (e.g. tcp://host:8786) instead.")
@click.option("--no-cache", is_flag=True,
              help="Recompute every point (the results still refresh the cache).")
@click.option("--cache", "cache_dir", type=click.Path(path_type=Path), metavar="DIR",
              help="Cache folder [default: the user's cache dir, batrig/studies].")
@click.option("--pitch-speed", type=SWING_SPEED, metavar="MPS",
              help="Pitch speed, m/s [default 27: the paper states none].")
@click.option("--swing-speed", type=SWING_SPEED, metavar="MPS",
              help="Swing speed at the 6-in point for figs 7, 8, 11, 12, m/s [default 22].")
@click.option("--locations", metavar="GRID",
              help="Impact locations, mm from the knob: START:STOP:STEP or a,b,c "
                   "[default 450:800:10].")
@click.option("--location", type=LOCATION_MM, metavar="MM",
              help="Impact location of figs 9-10, mm from the knob [default 700].")
@click.option("--walls", metavar="GRID",
              help="Aluminum barrel walls of figs 9-10, mm [default 2:4:0.5].")
@mesh_option(None, "Ball mesh [default: default].", show_default=False)
@click.option("--bat", "bats", multiple=True, metavar="NAME|FILE",
              help="Your bat, swept beside the paper's in figs 8, 11 and 12 (repeatable).")
@click.option("--grip-stiffness", type=float, metavar="MN/M",
              help="Grips at the pivot, MN/m, for fig12's gripped curves and durability "
                   "[default: fig12 the cited rubber grips, durability the rigid pin].")
@click.option("--grip-damping", type=float, metavar="NS/M",
              help="The grips' dashpot, N s/m [default 0 with --grip-stiffness].")
@click.option("--reaction-cutoff", type=float, metavar="HZ",
              help="Cut-off of the filtered pivot reaction (fig12, durability), Hz [default 300].")
def study(name: str, out_dir: Path, as_json: bool, workers: int | None, scheduler: str | None,
          no_cache: bool, cache_dir: Path | None, pitch_speed: float | None,
          swing_speed: float | None, locations: str | None, location: float | None,
          walls: str | None, mesh: str | None, bats: tuple[str, ...],
          grip_stiffness: float | None, grip_damping: float | None,
          reaction_cutoff: float | None) -> None:
    """Reproduce a figure or table of the paper (or `all` of them, with a report).

    NAME is one of table1, table5, fig2, fig6, fig7, fig8, fig9, fig10, fig11, fig12, hoop,
    durability, all.
    """
    # Imported here: the studies load matplotlib, which other commands need not pay for (and
    # a run that the cache answers whole does not load it either: see studycache).
    from ..studies import study_module
    from ..studies.cache import ResultCache, default_cache_dir
    from ..studies.report import write_report
    from ..studies.runner import Runner
    from ..studies.studycache import StudyStore, StudyWriter, must_compute

    options = {"--pitch-speed": pitch_speed, "--swing-speed": swing_speed,
               "--locations": locations, "--location": location, "--walls": walls,
               "--mesh": mesh, "--bat": bats or None, "--grip-stiffness": grip_stiffness,
               "--grip-damping": grip_damping, "--reaction-cutoff": reaction_cutoff}
    names = list(NAMES) if name == "all" else [name]
    if name != "all":
        takes = study_module(name).TAKES
        extra = [o for o, v in options.items() if v is not None and o not in takes]
        if extra:
            allowed = ", ".join(sorted(takes)) or "none of them"
            raise StudyError(f"{name} does not take {extra[0]} (it takes: {allowed})")
    if scheduler is not None and workers is not None:
        raise StudyError("--workers and --scheduler: give one (a cluster has its own workers)")
    settings = StudySettings(**_given_settings(options))
    if out_dir.exists() and not out_dir.is_dir():
        raise StudyError(f"--out '{out_dir}' is a file: give a folder")
    try:  # made now, so that a folder that cannot be is said before any study runs
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise StudyError(f"--out '{out_dir}': cannot make the folder "
                         f"({exc.strerror or exc})") from exc
    n_workers = workers if workers is not None else (os.cpu_count() or 1)
    cache = ResultCache(cache_dir if cache_dir is not None else default_cache_dir())
    # Whole studies beside the points, in a folder no point key's fan-out can be named.
    store = StudyStore(cache.folder / "study")
    err = Console(stderr=True, highlight=False)
    show = err.is_terminal
    bar = Progress(TextColumn("{task.description:>7s}"), BarColumn(), MofNCompleteColumn(),
                   TimeElapsedColumn(), console=err, transient=False, disable=not show)
    t0 = time.perf_counter()
    with Runner(n_workers, scheduler, cache, read_cache=not no_cache) as runner, bar, \
            StudyWriter(settings, runner, out_dir, store, read=not no_cache) as writer:
        if must_compute(names, settings, store, read=not no_cache):
            runner.start()  # the workers start while the first studies import and run here
        for n in names:
            writer.submit(n, _Bar(bar, n))
        done = writer.results()
    results = [r for r, _ in done]
    files = {r.name: f for r, f in done}
    stats = runner.stats
    run_info = {
        "backend": runner.describe(),
        "computed": stats.computed,
        "from_cache": stats.from_cache,
        "reused": stats.reused,
        "compute_s": round(stats.compute_s, 3),
        "wall_s": round(time.perf_counter() - t0, 3),
        "cache": str(cache.folder),
    }
    for line in runner.warnings:
        err.print(f"warning: {line}", markup=False)
    if runner.warnings:
        run_info["warnings"] = runner.warnings
    report = None
    if name == "all":
        header = {**_settings_text(settings), "run": _run_text(run_info)}
        pngs = {n: f["png"].read_bytes() for n, f in files.items() if "png" in f}
        report = write_report(results, out_dir, header, pngs)
    if as_json:
        emit_json({
            "studies": [r.as_json(rows=False)
                        | {"files": {kind: str(p) for kind, p in files[r.name].items()}}
                        for r in results],
            "report": None if report is None else {k: str(p) for k, p in report.items()},
            "run": run_info,
        })
        return
    con = console()
    for r in results:
        _print_study(con, r, files[r.name])
    if report is not None:
        con.print(f"report: {report['md']}, {report['html']}")
    con.print(_run_text(run_info))
