"""plc.supervision.Supervisor: a zero or span averages the last 500 samples of each kind."""

from __future__ import annotations

import can
import pytest

from plc.fieldbus import database
from plc.image import ProcessImage
from plc.packing import layout
from plc.states import Command, State
from plc.supervision import SAMPLES_KEPT, Supervisor
from tests.plc_field import plc_config

FRAME_NS = 800_000  # the sample frames' period
HOME = 1  # SwitchStates.States bit 0: the home switch (SWITCH_CHANNELS order)


def frame(name: str, values: dict, t_ns: int) -> can.Message:
    """One frame of the DBC, stamped t_ns."""
    lay = layout(name)
    return can.Message(arbitration_id=lay.frame_id, data=lay.encode(values),
                       timestamp=t_ns * 1e-9)


def samples(i: int, torque: int, angle: float) -> tuple[dict, dict]:
    """Frame i's TorqueSamples and AngleSamples: torques step by 1 N m a sample."""
    return ({**{f"Torque{k}": torque + 4 * i + k for k in range(4)}, "Seq": i % 16,
             **{f"Sat{k}": 0 for k in range(4)}},
            {**{f"Angle{k}": angle + 0.025 * ((i + k) % 2) for k in range(4)}, "Seq": i % 16,
             **{f"Sat{k}": 0 for k in range(4)}})


@pytest.fixture
def at_rest() -> tuple[Supervisor, list[float], list[float]]:
    """A supervisor fed 300 frames of each kind (more than it keeps), the bat home and
    still; the torque and angle samples as the DBC decodes them, oldest first."""
    sup, image = Supervisor(plc_config()), ProcessImage(database())
    torques, angles = [], []
    for i in range(300):
        t = (i + 1) * FRAME_NS
        tq, an = samples(i, -500, 2.0)
        msgs = [frame("TorqueSamples", tq, t), frame("AngleSamples", an, t)]
        if i == 0:
            msgs.append(frame("SwitchStates", {"States": HOME, "Seq": 0}, t))
        image.load(msgs)
        sup.read(image, t)
        torques += [layout("TorqueSamples").decode(msgs[0].data)[f"Torque{k}"] for k in range(4)]
        angles += [layout("AngleSamples").decode(msgs[1].data)[f"Angle{k}"] for k in range(4)]
    return sup, torques, angles


def test_zero_averages_the_last_samples(at_rest) -> None:
    sup, torques, angles = at_rest
    log: list = []
    sup.calibrate_sensor(Command.ZERO, 0.0, State.IDLE, 300 * FRAME_NS, log)
    # exactly the mean of the newest SAMPLES_KEPT samples, summed oldest first as they came
    kept = torques[-SAMPLES_KEPT:]
    assert sup.torque_offset == sum(kept) / len(kept)
    assert sup.angle_offset == sum(angles[-SAMPLES_KEPT:]) / SAMPLES_KEPT
    assert log[-1].fields["torque_nm"] == sup.torque_offset


def test_span_scales_against_the_zero(at_rest) -> None:
    sup, torques, _ = at_rest
    sup.calibrate_sensor(Command.SPAN, 100.0, State.IDLE, 300 * FRAME_NS, log := [])
    # no zero yet: the offset is 0, the mean of the kept torques is the span's reading
    mean = sum(torques[-SAMPLES_KEPT:]) / SAMPLES_KEPT
    assert sup.torque_scale == 100.0 / mean
    assert log[-1].fields["torque_scale"] == sup.torque_scale
