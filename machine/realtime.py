"""The machine and the host as processes of their own, on the wall clock, on a real bus.

For hardware-in-the-loop use the emulated machine's devices run in real time on any
python-can bus (udp_multicast on one host, socketcan/vcan, a real adapter), so that a
PLC in another process (or a real one) controls them. Processes meet on one session
clock: nanoseconds of CLOCK_MONOTONIC (system-wide on Linux) from an agreed epoch, which
is what the frames' microsecond stamps count.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass, field
from typing import Any

import can

from plc.fieldbus import database
from plc.states import Command, Mode, State
from solver.ball import Ball
from solver.bat import Bat
from solver.batimpact import bat_impact

from .config import MachineConfig
from .faults import Fault, FaultInjector
from .host import HostClient
from .machinestep import MachineStep
from .rig import Rig

STEP_NS = 1_000_000


def session_now(epoch_ns: int) -> int:
    """Session time (ns) on the shared clock."""
    return time.monotonic_ns() - epoch_ns


def wait_for(epoch_ns: int) -> None:
    """Sleep until the session clock starts."""
    while time.monotonic_ns() < epoch_ns:
        time.sleep(min(0.01, (epoch_ns - time.monotonic_ns()) * 1e-9))


@dataclass
class MachineRunStats:
    """What a real-time machine run did."""

    steps: int = 0
    late_steps: int = 0  # steps that started more than a step behind the clock
    max_lag_ms: float = 0.0
    frames_out: int = 0
    commands_in: int = 0
    feed_reloads: int = 0  # times the operator refilled the empty magazine
    commands_refused: int = 0  # short payloads, values outside the DBC's range
    last_refused: str = ""
    impacts: list[dict[str, Any]] = field(default_factory=list)


def run_machine(machine: MachineConfig, bat: Bat, ball: Ball, bus: can.BusABC, epoch_ns: int,
                duration_s: float, seed: int = 0, mesh: str = "coarse",
                faults: list[Fault] | None = None,
                stop: threading.Event | None = None,
                reload_feed: bool = True) -> MachineRunStats:
    """Step the machine on the wall clock; its devices talk on `bus`. With `reload_feed`
    the operator refills the ball magazine once it is empty (the ball has left it)."""
    rig = Rig(machine, bat, seed)
    feed = rig.feed if reload_feed else None
    db = database()
    sender = {m.frame_id: m.senders[0] for m in db.messages}
    stats = MachineRunStats()
    # Load the solver's compiled kernels now, not at the first impact in real time.
    bat_impact(bat, ball, 0.7 * bat.length_m, 10.0, 10.0, mesh=mesh)
    wait_for(epoch_ns)
    t = 0
    end = int(duration_s * 1e9)
    step = MachineStep(rig, FaultInjector(faults or [], seed), ball, mesh, machine.impact_rad)
    while t < end and (stop is None or not stop.is_set()):
        t += STEP_NS
        lag = session_now(epoch_ns) - t
        if lag < 0:
            time.sleep(-lag * 1e-9)
        elif lag > STEP_NS:
            stats.late_steps += 1
            stats.max_lag_ms = max(stats.max_lag_ms, lag * 1e-6)
        if feed is not None and feed.balls == 0 and feed.capacity > 0:
            feed.load()
            stats.feed_reloads += 1
        hit = step.advance(t)
        if hit is not None and hit.result is not None:
            stats.impacts.append({"t_s": t * 1e-9, "hit_speed_mps": hit.result.hit_speed_m_s,
                                  "location_mm": hit.contact.location_m * 1e3})
        for msg in step.frames(t):
            bus.send(msg)
            stats.frames_out += 1
        while (msg := bus.recv(timeout=0.0)) is not None:
            if sender.get(msg.arbitration_id) == "PLC":
                stats.commands_in += int(step.command(msg, t))
        stats.steps += 1
    stats.commands_refused = rig.rejected
    stats.last_refused = rig.last_rejected
    return stats


def run_host(bus: can.BusABC, epoch_ns: int, shots: list[tuple[float, float, float]],
             timeout_s: float = 60.0) -> list[dict[str, Any] | None]:
    """Reset the PLC, request each shot (location mm, swing, pitch) and collect reports."""
    host = HostClient(bus)
    wait_for(epoch_ns)
    reports: list[dict[str, Any] | None] = []

    def pump(until: Any, limit_s: float) -> bool:
        end = time.monotonic() + limit_s
        while time.monotonic() < end:
            host.read()
            if until():
                return True
            time.sleep(0.001)
        return False

    for k, (loc, swing, pitch) in enumerate(shots, start=1):
        if host.state is not State.IDLE:
            host.command(session_now(epoch_ns), Command.RESET)
            pump(lambda: host.state is State.IDLE, 5.0)
        host.request(session_now(epoch_ns), k, swing, pitch, loc)
        time.sleep(0.005)
        mode = Mode.PITCH_ONLY if swing == 0 else Mode.AUTO
        host.command(session_now(epoch_ns), Command.START, mode)
        pump(lambda k=k: host.report(k) is not None, timeout_s)
        reports.append(host.report(k))
    return reports
