"""Whole studies from the cache: the same bytes as a fresh run, the same counts, nothing drawn."""

from __future__ import annotations

import contextlib
import dataclasses
import io
import json
import math
import subprocess
import sys
import threading

import numpy as np
import pytest

from machine.cli.main import main
from machine.studies import studycache
from machine.studies.output import Check, StudyOutput
from machine.studies.runner import Runner
from machine.studies.settings import StudySettings
from machine.studies.studycache import StudyEntry, StudyStore, run_study, study_key
from solver.bat import load_bat

REDUCED = ("--mesh", "coarse", "--locations", "500:800:100", "--walls", "2.5,3.5", "--workers",
           "2")
FILES = ("csv", "json", "png")
LOADED = """
import json, sys
from machine.cli.main import main
try:
    main({argv!r})
except SystemExit as exc:
    assert not exc.code, exc.code
print(json.dumps(sorted({{m.split('.')[0] for m in sys.modules}} & {{'matplotlib', 'numba'}})))
"""


def _study_all(root, out: str, *extra: str) -> dict:
    """`batrig study all --json` in this process, on the reduced grid, cache in root/cache."""
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        main(["study", "all", "--out", str(root / out), "--cache", str(root / "cache"),
              *REDUCED, *extra, "--json"])
    return json.loads(buf.getvalue())


def _bytes(folder) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.suffix[1:] in FILES}


def _report_body(folder) -> list[str]:
    # The report differs between runs only in its run line (times, counts).
    return [ln for ln in (folder / "report.md").read_text().splitlines()
            if not ln.startswith("- run:")]


@pytest.fixture(scope="module")
def first(tmp_path_factory):
    """(root, JSON) of `study all` computed from nothing into root/first."""
    root = tmp_path_factory.mktemp("studycache")
    return root, _study_all(root, "first")


def test_stored_studies_give_the_same_bytes_and_counts_and_draw_nothing(first) -> None:
    root, ran = first
    assert ran["run"]["computed"] > 0 and ran["run"]["from_cache"] == 0
    # A fresh process: the stored studies answer everything, so neither the solver's kernels
    # nor matplotlib are loaded.
    argv = ["study", "all", "--out", str(root / "again"), "--cache", str(root / "cache"),
            *REDUCED, "--json"]
    done = subprocess.run([sys.executable, "-c", LOADED.format(argv=argv)], capture_output=True,
                          text=True, check=True, timeout=300)
    lines = done.stdout.strip().splitlines()
    assert json.loads(lines[-1]) == []
    again = json.loads("\n".join(lines[:-1]))
    assert _bytes(root / "again") == _bytes(root / "first")
    assert _report_body(root / "again") == _report_body(root / "first")
    # Counted as the point cache would count them: every point computed before comes from
    # the cache, and the same points are shared between studies.
    assert again["run"]["computed"] == 0
    assert again["run"]["from_cache"] == ran["run"]["computed"]
    assert again["run"]["reused"] == ran["run"]["reused"]
    assert [s["checks"] for s in again["studies"]] == [s["checks"] for s in ran["studies"]]


def test_a_missing_study_is_run_with_its_points_from_the_cache(first) -> None:
    root, ran = first
    for entry in (root / "cache" / "study").glob("*.json"):
        if json.loads(entry.read_text())["output"]["name"] == "fig8":
            entry.unlink()
    again = _study_all(root, "missing")
    assert again["run"]["computed"] == 0
    # fig8's points that earlier stored studies counted are shared, the rest from the cache:
    # the same totals as a run that reads every point from the cache.
    assert again["run"]["from_cache"] == ran["run"]["computed"]
    assert again["run"]["reused"] == ran["run"]["reused"]
    assert _bytes(root / "missing") == _bytes(root / "first")


def test_no_cache_reads_neither_store(first) -> None:
    root, ran = first
    fresh = _study_all(root, "fresh", "--no-cache")
    assert fresh["run"]["computed"] == ran["run"]["computed"]
    assert _bytes(root / "fresh") == _bytes(root / "first")


def test_key_covers_name_settings_code_and_libraries(monkeypatch) -> None:
    base = StudySettings()
    key = study_key("fig8", base)
    assert study_key("fig8", StudySettings()) == key
    assert study_key("fig11", base) != key
    for changed in (dataclasses.replace(base, pitch_speed_m_s=27.000000000000004),  # one ulp
                    dataclasses.replace(base, locations_mm=(500.0, 600.0)),
                    dataclasses.replace(base, mesh="coarse"),
                    dataclasses.replace(base, bats=(load_bat("ash"),))):
        assert study_key("fig8", changed) != key
    monkeypatch.setattr(studycache, "code_version", lambda: "edited plots")
    assert study_key("fig8", base) != key
    monkeypatch.undo()
    monkeypatch.setattr(studycache, "library_versions", lambda: {"matplotlib": "9.9"})
    assert study_key("fig8", base) != key


def _output(**kw) -> StudyOutput:
    fields = {"name": "fig8", "title": "t", "conditions": {"locations_mm": [500.0], "w": (2.0,)},
              "rows": [{"a": 0.1 + 0.2, "b": None, "c": math.nan, "d": -0.0, "e": 5e-324,
                        "f": np.float64(1 / 3), "g": np.int64(7), "h": np.bool_(True),
                        "i": "ash"}],
              "derived": {"nested": {"t": (1.0, (2.0, 3)), "inf": math.inf}},
              "checks": [Check("w", "p", "b", "d", None), Check("x", "y", "z", "—", True)],
              "notes": ["n"], "png": b"\x89PNG\r\n\x1a\n\x00raw"}
    return StudyOutput(**{**fields, **kw})


def test_entry_round_trip_keeps_every_value_and_kind(tmp_path) -> None:
    store = StudyStore(tmp_path)
    o = _output()
    assert store.write("k" * 64, StudyEntry(o, ("p1", "p2", "p1")))
    back = store.read("k" * 64)
    assert back is not None and back.points == ("p1", "p2", "p1")
    b = back.output
    assert (b.name, b.title, b.notes, b.checks, b.png) == (o.name, o.title, o.notes, o.checks,
                                                            o.png)
    assert b.conditions == o.conditions and isinstance(b.conditions["w"], tuple)
    assert b.derived["nested"]["t"] == (1.0, (2.0, 3)) and b.derived["nested"]["inf"] == math.inf
    row, was = dict(b.rows[0]), o.rows[0]
    assert math.isnan(row.pop("c")) and math.copysign(1.0, row["d"]) == -1.0
    assert row == {k: v for k, v in was.items() if k != "c"}
    assert type(row["g"]) is int and type(row["h"]) is bool
    assert b.as_json() == o.as_json()  # NaN is None there, numpy scalars Python numbers
    assert not list(tmp_path.glob("*.part*"))


def test_what_json_cannot_carry_is_not_stored(tmp_path) -> None:
    store = StudyStore(tmp_path)
    for bad in ({"arr": np.arange(3)}, {1: "int key"}, {"s": {1, 2}}):
        assert not store.write("b" * 64, StudyEntry(_output(derived=bad), ()))
    assert not list(tmp_path.iterdir())


def test_unreadable_entries_are_misses(tmp_path) -> None:
    store = StudyStore(tmp_path)
    assert store.read("c" * 64) is None
    store.write("c" * 64, StudyEntry(_output(), ()))
    path = tmp_path / f"{'c' * 64}.json"
    text = path.read_text()
    for damaged in (text[: len(text) // 2], text.replace('"png":"', '"png":"!'), "[]", ""):
        path.write_text(damaged)
        assert store.read("c" * 64) is None


def test_run_study_stores_and_answers_without_the_runner(tmp_path) -> None:
    settings = StudySettings(mesh="coarse", locations_mm=(500.0, 700.0))
    store = StudyStore(tmp_path)
    with Runner(1) as runner:
        first = run_study("table1", settings, runner, store=store)
    with Runner(1) as runner:
        again = run_study("table1", settings, runner, store=store)
        assert runner._backend is None
    assert again.rows == first.rows and again.png == first.png and first.png is not None


def test_matplotlib_runs_on_the_writer_thread_only_and_a_table_asks_no_points(
        first, monkeypatch) -> None:
    # The thread that feeds the workers must never wait on matplotlib (making or drawing a
    # figure), and table1, which the writer thread runs while fig2 and fig8 ask for points,
    # must not be stored with their points (every point here comes from the point cache).
    from matplotlib.figure import Figure

    from machine.studies.cache import ResultCache
    from machine.studies.grid import parse_locations, parse_walls

    root, _ = first
    threads: list[str] = []
    made = Figure.__init__

    def record(self, *args, **kwargs):
        threads.append(threading.current_thread().name)
        made(self, *args, **kwargs)

    monkeypatch.setattr(Figure, "__init__", record)
    settings = StudySettings(mesh="coarse", locations_mm=parse_locations("500:800:100"),
                             walls_mm=parse_walls("2.5,3.5"))
    store = StudyStore(root / "threads-store")
    names = ("table1", "fig2", "fig8")
    with Runner(2, cache=ResultCache(root / "cache")) as runner, \
            studycache.StudyWriter(settings, runner, root / "threads", store) as writer:
        for name in names:
            writer.submit(name)
        done = writer.results()
        assert runner._backend is None and runner.stats.computed == 0
    assert [o.name for o, _ in done] == list(names)
    assert len(threads) == len(names) and all(t.startswith("batrig-study-writer") for t in threads)
    stored = [store.read(study_key(n, settings)) for n in names]
    assert stored[0] is not None and stored[0].points == ()
    assert all(s is not None and s.points for s in stored[1:])
    written = _bytes(root / "threads")
    assert written == {k: v for k, v in _bytes(root / "first").items()
                       if k.split(".")[0] in names}


def test_a_static_study_that_asks_the_runner_is_refused(monkeypatch) -> None:
    # table1 runs on the writer thread beside the point studies, whose Runner is not
    # thread-safe: a static study asking it for anything must fail at once, not race.
    from machine.studies import study_module

    def asks(ctx):
        return ctx.runner.mark()

    monkeypatch.setattr(study_module("table5"), "run", asks)
    with pytest.raises(studycache.StudyError, match="static study 'table5' asked the runner"):
        studycache._execute("table5", None, StudySettings(mesh="coarse"), None, None)
