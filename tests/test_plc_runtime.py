"""The scan-cycle runtime on a python-can virtual bus: I/O image, heartbeat, timing."""

from __future__ import annotations

import uuid

import can
import pytest

from plc.fieldbus import database
from plc.image import ProcessImage
from plc.packing import layout
from plc.runtime import MS_NS, ScanRuntime


@pytest.fixture
def buses():
    """Two virtual buses on a channel of their own: the PLC's and a field tool's."""
    channel = f"plc-{uuid.uuid4()}"
    plc_bus = can.Bus(channel=channel, interface="virtual", preserve_timestamps=True)
    field = can.Bus(channel=channel, interface="virtual", preserve_timestamps=True)
    yield plc_bus, field
    plc_bus.shutdown()
    field.shutdown()


class Echo:
    """Copies the guard-door state into the regulator setpoint, one frame per edge."""

    def __init__(self) -> None:
        self.seen: list[tuple[int, float]] = []

    def scan(self, image: ProcessImage, now_ns: int) -> None:
        for frame in image.events("SafetyState"):
            self.seen.append((now_ns, frame.timestamp_s))
            image.send("RegulatorCmd", {"Setpoint_bar": 2.0 + frame.signals["GuardClosed"],
                                        "Seq": frame.signals["Seq"]})


def safety_frame(closed: int, t_s: float, seq: int = 0) -> can.Message:
    spec = layout("SafetyState")  # sealed: the PLC takes only frames with a valid E2E check
    data = spec.encode({"GuardClosed": closed, "EStopOk": 1, "Seq": seq % 256,
                        "ChangeTime_us": 0})
    return can.Message(arbitration_id=spec.frame_id, data=data, is_extended_id=False,
                       timestamp=t_s)


def received(bus: can.BusABC) -> list[can.Message]:
    out = []
    while (msg := bus.recv(timeout=0.0)) is not None:
        out.append(msg)
    return out


def test_lockstep_scan_io_and_heartbeat(buses) -> None:
    plc_bus, field = buses
    if "RegulatorCmd" not in [m.name for m in database().messages]:
        pytest.skip("DBC has no RegulatorCmd frame")
    prog = Echo()
    rt = ScanRuntime(plc_bus, prog, scan_ns=MS_NS)
    field.send(safety_frame(1, 0.0004))
    rt.scan(1 * MS_NS)
    frames = received(field)
    names = [database().get_message_by_frame_id(m.arbitration_id).name for m in frames]
    assert names == ["RegulatorCmd", "Heartbeat_PLC"]
    # Outputs carry the controller's time; the input's own timestamp reached the program.
    assert frames[0].timestamp == pytest.approx(1e-3)
    assert prog.seen == [(MS_NS, pytest.approx(0.0004))]
    rt.scan(2 * MS_NS)
    assert received(field) == []  # no input, no output; heartbeat not due for 100 ms


def test_lockstep_is_deterministic(buses) -> None:
    plc_bus, field = buses

    def run() -> list[bytes]:
        rt = ScanRuntime(plc_bus, Echo(), scan_ns=MS_NS)
        out = []
        for k in range(300):
            if k % 7 == 0:
                field.send(safety_frame(k % 2, k * 1e-3, seq=k // 7))
            rt.scan(k * MS_NS)
            out += [bytes(m.data) + m.arbitration_id.to_bytes(2, "little")
                    + int(round(m.timestamp * 1e9)).to_bytes(8, "little")
                    for m in received(field)]
        return out

    assert run() == run()


def test_bad_frames_are_counted_not_fatal(buses) -> None:
    plc_bus, field = buses
    rt = ScanRuntime(plc_bus, Echo())
    field.send(can.Message(arbitration_id=0x7FF, data=b"\x01", is_extended_id=False))
    spec = database().get_message_by_name("SafetyState")
    field.send(can.Message(arbitration_id=spec.frame_id, data=b"\x01", is_extended_id=False))
    rt.scan(0)
    assert rt.image.bad_frames == 2 and "0x" in rt.image.last_bad


def test_realtime_keeps_its_period(buses) -> None:
    # 1 ms cycles with absolute deadlines for 0.2 s: the cycles at 1 ... 199 ms, each either
    # scanned or, after an overrun on a loaded machine, skipped and counted; never caught up
    # in a burst, and none lost to drift (a loop that slept a period after each scan would
    # fall short of the count by its scans' durations).
    plc_bus, _ = buses
    rt = ScanRuntime(plc_bus, Echo(), scan_ns=MS_NS)
    stats = rt.run_realtime(duration_s=0.2)
    summary = stats.summary()
    cycles = len(range(MS_NS, 200 * MS_NS, MS_NS))
    assert summary["scans"] + summary["skipped"] == cycles
    assert summary["skipped"] == 0 or summary["overruns"] >= 1
    assert summary["scan_median_ms"] < 1.0


def test_bad_scan_time() -> None:
    with pytest.raises(ValueError, match="scan time"):
        ScanRuntime(None, Echo(), scan_ns=0)  # type: ignore[arg-type]


def test_fields_of_a_frame_are_its_signals_in_order() -> None:
    # the supervisor reads the sample frames through InFrame.fields: the values .signals
    # gives, whether the frame is still undecoded (a longer payload cut as decode cuts it)
    # or decoded already
    image = ProcessImage(database())
    lay = layout("AngleSamples")
    data = lay.encode({"Angle0": -20.0, "Angle1": 12.5, "Angle2": 389.575, "Angle3": 0.0,
                       "Seq": 7, "Sat0": 0, "Sat1": 1, "Sat2": 0, "Sat3": 0})
    order = ("Angle3", "Angle0", "Sat1", "Seq")
    for payload in (data, data + b"\xff"):
        image.load([can.Message(arbitration_id=lay.frame_id, data=payload, timestamp=1.0,
                                is_extended_id=False)])
        frame = image.latest["AngleSamples"]
        lazy = frame.fields(order)
        assert lazy == tuple(frame.signals[n] for n in order) == (0.0, -20.0, 1, 7)
        assert frame.fields(order) == lazy  # decoded by now: from the dict
