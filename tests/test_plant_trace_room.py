"""The quiet plant's traces written into room handed out by the plant: every chunk its own."""

from __future__ import annotations

import numpy as np

from machine.config.machine import load_machine
from machine.plant.plant import TRACE_ROOM_ADVANCES, Plant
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
