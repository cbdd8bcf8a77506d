"""The study cache: keys that cover the whole input, and entries that come back bit for bit."""

from __future__ import annotations

import dataclasses
import sys

import numpy as np
import pytest

from machine.studies import cache as cache_mod
from machine.studies.cache import ResultCache, cache_key, default_cache_dir
from machine.studies.points import ImpactPoint, Outcome, WallPoint
from machine.studies.wallscale import with_barrel_wall
from solver.ball import load_ball
from solver.bat import load_bat

ASH = load_bat("ash")
BALL = load_ball("traditional")
POINT = ImpactPoint(ASH, BALL, 0.70, 22.0, 27.0, "coarse")


@pytest.mark.parametrize(
    "changed",
    [
        dataclasses.replace(POINT, location_m=0.7000000000000001),  # one ulp
        dataclasses.replace(POINT, swing_speed_m_s=13.0),
        dataclasses.replace(POINT, pitch_speed_m_s=27.5),
        dataclasses.replace(POINT, mesh="default"),
        dataclasses.replace(POINT, ball=load_ball("synthetic")),
        dataclasses.replace(POINT, ball=dataclasses.replace(BALL, G0_Pa=BALL.G0_Pa * 1.001)),
        dataclasses.replace(POINT, bat=ASH.with_density_scale(1.15)),
        dataclasses.replace(POINT, bat=dataclasses.replace(
            ASH, material=dataclasses.replace(ASH.material, E1=ASH.material.E1 * 1.001))),
        dataclasses.replace(POINT, bat=load_bat("reinforced")),
        WallPoint(BALL, 27.0, "coarse"),
    ],
)
def test_any_change_of_input_changes_the_key(changed) -> None:
    assert cache_key(changed) != cache_key(POINT)


def test_same_input_same_key_and_notes_do_not_count() -> None:
    # A freshly loaded bat is equal content: same key. `notes` (compare=False) is prose.
    assert cache_key(ImpactPoint(load_bat("ash"), load_ball("traditional"), 0.70, 22.0, 27.0,
                                 "coarse")) == cache_key(POINT)
    quiet = dataclasses.replace(POINT, bat=dataclasses.replace(ASH, notes="edited comment"))
    assert cache_key(quiet) == cache_key(POINT)


def test_wall_scaling_changes_the_key() -> None:
    alu = load_bat("aluminum")
    a = ImpactPoint(with_barrel_wall(alu, 2.5), BALL, 0.7, 31.0, 27.0, "coarse")
    b = ImpactPoint(with_barrel_wall(alu, 3.5), BALL, 0.7, 31.0, 27.0, "coarse")
    assert cache_key(a) != cache_key(b)


def test_solver_version_is_in_the_key(monkeypatch) -> None:
    before = cache_key(POINT)
    monkeypatch.setattr(cache_mod, "solver_version", lambda: "an edited solver")
    assert cache_key(POINT) != before


def test_round_trip_is_bit_identical(tmp_path) -> None:
    # Values that do not survive a decimal print (0.1 + 0.2), None, a subnormal, arrays.
    o = Outcome({"a": 0.1 + 0.2, "b": None, "c": 5e-324, "d": -0.0},
                np.linspace(0, 1e-3, 7) ** 1.5, np.array([0.0, 1 / 3, 2e4 / 7]))
    store = ResultCache(tmp_path)
    store.write("ab" + "0" * 62, o)
    back = store.read("ab" + "0" * 62)
    assert back is not None and back.same_as(o)
    assert np.signbit(back["d"])
    assert not list(tmp_path.rglob("*.part*"))


def test_unreadable_entries_are_misses(tmp_path) -> None:
    store = ResultCache(tmp_path)
    key = "cd" + "1" * 62
    assert store.read(key) is None
    path = tmp_path / "cd" / f"{key}.npz"
    path.parent.mkdir()
    path.write_bytes(b"half an entry")
    assert store.read(key) is None


def test_default_folder_is_the_users_cache(monkeypatch, tmp_path) -> None:
    monkeypatch.setattr(sys, "platform", "linux")  # the one sys: kernelcache reads it
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert default_cache_dir() == tmp_path / "batrig" / "studies"


def test_key_is_the_hash_of_the_canonical_document() -> None:
    # The key's text is assembled from each model's text made once (cache.key_text); it must
    # be the very JSON of the whole document, so that keys are the same as ever.
    import hashlib
    import json

    alu = with_barrel_wall(load_bat("aluminum"), 2.5)
    for point in (POINT, dataclasses.replace(POINT, location_m=0.7000000000000001),
                  ImpactPoint(alu, load_ball("synthetic"), 0.7, 31.0, 27.0, "fine"),
                  WallPoint(BALL, 49.0, "default")):
        for _ in range(2):  # the second time from the models' stored texts
            doc = {"format": cache_mod.CACHE_FORMAT, "solver": cache_mod.solver_version(),
                   "libraries": cache_mod.library_versions(),
                   "point": cache_mod.canonical(point)}
            text = json.dumps(doc, sort_keys=True, separators=(",", ":"), allow_nan=True)
            assert cache_key(point) == hashlib.sha256(text.encode()).hexdigest()
