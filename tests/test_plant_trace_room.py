"""The quiet plant's chunks: traces written into room the plant hands out (every chunk its
own), the chunks made without their frozen __init__ (the same objects)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from machine.config.machine import load_machine
from machine.plant.drive import DriveChunk
from machine.plant.plant import (
    TRACE_ROOM_ADVANCES,
    TRACE_ROOM_MAX_STEPS,
    Plant,
    PlantChunk,
    frozen,
)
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


def test_a_long_advance_has_arrays_of_its_own_and_leaves_the_shared_blocks_small() -> None:
    """A long quiet advance (Rig.step_to far ahead) gets arrays of exactly its size; the
    1 ms advances after it share blocks of at most TRACE_ROOM_ADVANCES x TRACE_ROOM_MAX_STEPS
    rows, not slices of the long one's block (which each of them kept alive before: 134 MiB
    after a 1 s advance). Every chunk's numbers are still the parts' own, to the bit,
    across the sizes that share and those that do not."""
    plant, parts = _plant(), _plant()
    limit = TRACE_ROOM_ADVANCES * TRACE_ROOM_MAX_STEPS
    dt = plant.dt_ns
    t = 0
    for n in (50, 1000, 50, 50, TRACE_ROOM_MAX_STEPS, TRACE_ROOM_MAX_STEPS + 1, 50, 7):
        assert plant.drive.quiet and plant.pitcher.quiet  # the fused kernel's case
        t += n * dt
        c = plant.advance_to(t)
        for a in (c.drive.t_ns, c.drive.rows, c.pitcher.rows):
            assert a.shape[0] == n
            block = a if a.base is None else a.base
            if n > TRACE_ROOM_MAX_STEPS:
                assert block is a  # its own, exactly n rows
            else:
                assert block.shape[0] <= limit
        drive, wheels = parts.drive.advance_to(t), parts.pitcher.advance_to(t)
        assert np.array_equal(c.drive.t_ns, drive.t_ns)
        assert np.array_equal(c.drive.rows, drive.rows)
        assert np.array_equal(c.pitcher.rows, wheels.rows)


def test_the_fused_kernel_refuses_arrays_shorter_than_the_advance() -> None:
    """advance_quiet writes n = len(times) rows unchecked by numba: rows or wheel rows of
    another length are refused before a sub-step is written."""
    plant = _plant()
    room = plant._trace_room
    for short in (1, 2):  # the drive's rows, then the wheels'

        def shorter(n: int, short: int = short) -> tuple:
            arrays = list(room(n))
            arrays[short] = arrays[short][: n - 1]
            return tuple(arrays)

        plant._trace_room = shorter  # type: ignore[method-assign]
        with pytest.raises(ValueError, match="advance_quiet: rows"):
            plant.advance_to(1_000_000)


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
