"""The quiet plant's chunks: traces written into room the plant hands out (every chunk its
own), the chunks made without their frozen __init__ (the same objects)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from machine.config.machine import load_machine
from machine.plant.drive import DriveChunk
from machine.plant.plant import TRACE_ROOM_ADVANCES, Plant, PlantChunk, frozen
from solver.bat import load_bat


def _plant() -> Plant:
    return Plant(load_machine(), load_bat("ash"), np.random.default_rng(0), pressure_pa_g=3e5,
                 rpm=(1000.0, 1000.0))


def test_quiet_chunks_keep_their_own_traces_as_the_parts_make_them() -> None:
    plant = _plant()
    # past one block of room, into the next: the chunks of the first block must keep their
    # values while later ones are written
    steps = TRACE_ROOM_ADVANCES + 3
    chunks = []
    for i in range(steps):
        assert plant.drive.quiet and plant.pitcher.quiet  # the fused kernel's case
        chunks.append(plant.advance_to((i + 1) * 1_000_000))
    arrays = [a for c in chunks for a in (c.drive.t_ns, c.drive.rows, c.pitcher.rows)]
    for i, a in enumerate(arrays):
        for b in arrays[i + 1:]:
            # an advance's drive and wheel chunks share their times (as the parts' do)
            assert a is b or not np.shares_memory(a, b)
    # the parts advanced one by one (Drive.advance_to, Pitcher.advance_to: arrays of their
    # own) give every chunk's numbers to the bit: the room is written in full
    parts = _plant()
    for i, c in enumerate(chunks):
        t = (i + 1) * 1_000_000
        drive, wheels = parts.drive.advance_to(t), parts.pitcher.advance_to(t)
        assert np.array_equal(c.drive.t_ns, drive.t_ns)
        assert np.array_equal(c.drive.rows, drive.rows)
        assert np.array_equal(c.pitcher.rows, wheels.rows)


def test_frozen_gives_what_the_dataclass_init_gives() -> None:
    plant = _plant()
    chunk = plant.advance_to(1_000_000)
    for made in (chunk, chunk.drive, chunk.pitcher):
        cls = type(made)
        again = cls(*(getattr(made, f.name) for f in dataclasses.fields(cls)))
        assert vars(made).keys() == vars(again).keys()  # every field, in the same order
        assert all(vars(made)[k] is vars(again)[k] for k in vars(made))
        with pytest.raises(dataclasses.FrozenInstanceError):  # frozen still
            made.t_ns = 0  # type: ignore[misc]
    d = frozen(DriveChunk, t_ns=chunk.drive.t_ns, rows=chunk.drive.rows)
    assert type(d) is DriveChunk and d.col(0) is not None
    assert frozen(PlantChunk, t0_ns=0, t1_ns=0, drive=d, pitcher=chunk.pitcher,
                  new_flights=()) == PlantChunk(0, 0, d, chunk.pitcher)
