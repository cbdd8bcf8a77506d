"""The MCAP log of a real-time machine run: the records a lockstep session writes.

The real-time loop only hands over what it saw (one batch of frames a step, the impacts,
the fault and operator notes); a writer thread orders the frames by time, logs them raw and
decoded, and derives from the PLC's and the host's frames what a session takes from its own
PLC and host: state changes, shot requests and reports. The loop never waits on the file.
The result replays with `batrig replay` like a session's log.
"""

from __future__ import annotations

import heapq
import queue
import sys
import threading
import time
from typing import Any

import can

from plc.fieldbus import database

from .host import HostClient, fault_name, fault_text
from .impact import Hit
from .sessionlog import SessionRecorder

HORIZON_NS = 200_000_000  # frames reach the machine up to a few ms late: order within this
WAKE_S = 0.05  # the writer's period: small batches, each a short hold on the GIL
SWITCH_INTERVAL_S = 2e-4  # the loop gets the GIL back this soon from the writer thread


class RunLog:
    """Writes a real-time run to a SessionRecorder from a thread of its own; close() ends it."""

    def __init__(self, recorder: SessionRecorder) -> None:
        self.recorder = recorder
        self.log = recorder.log
        self._q: queue.SimpleQueue[tuple[str, Any]] = queue.SimpleQueue()
        self._pending: list[tuple[int, int, can.Message, str]] = []  # heap by (t, arrival)
        self._n = 0
        self._newest = 0
        self._host = HostClient(bus=None)  # type: ignore[arg-type] - fed frames, never reads
        self._db = database()
        self._request_id = self._db.get_message_by_name("ShotRequest").frame_id
        self._reported: set[int] = set()
        self._shot = 0  # the last shot requested (its id as the host sent it)
        self._truth: dict[str, Any] = {}
        self.error: BaseException | None = None
        self._previous_interval = sys.getswitchinterval()
        sys.setswitchinterval(SWITCH_INTERVAL_S)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="batrig-runlog", daemon=True)
        self._thread.start()

    # -- called from the real-time loop: cheap, never blocks ---------------------------

    def frames(self, batch: list[tuple[int, can.Message, str]]) -> None:
        """This step's frames as (t_ns, frame, sender)."""
        if batch:
            self._q.put(("frames", batch))

    def impact(self, hit: Hit) -> None:
        """The solver's result of an impact (logged at the contact's time)."""
        self._q.put(("impact", hit))

    def note(self, t_ns: int, text: str, name: str) -> None:
        """A line for /plc/log from the machine's side (fault injection, the operator)."""
        self._q.put(("note", (t_ns, text, name)))

    # -- the writer thread -------------------------------------------------------------

    def _run(self) -> None:
        try:
            while not self._stop.is_set():
                time.sleep(WAKE_S)
                self._take()
                self._write(self._newest - HORIZON_NS)
        except BaseException as exc:  # noqa: BLE001 - reported by close(), the log kept
            self.error = exc

    def _take(self) -> None:
        while True:
            try:
                kind, item = self._q.get_nowait()
            except queue.Empty:
                return
            if kind == "frames":
                for t, msg, sender in item:
                    self._n += 1
                    heapq.heappush(self._pending, (t, self._n, msg, sender))
                    if t > self._newest:
                        self._newest = t
            elif kind == "impact":
                self._impact(item)
            else:
                t, text, name = item
                self.log.plc_event(t, text, 3 if name == "fault" else 2, name=name)

    def _write(self, until_ns: int) -> None:
        pending, recorder = self._pending, self.recorder
        while pending and pending[0][0] <= until_ns:
            t, _, msg, sender = heapq.heappop(pending)
            recorder.can_frame(t, msg, sender)
            if sender == "PLC":
                self._plc_frame(t, msg)
            elif msg.arbitration_id == self._request_id:
                self._request(t, msg)

    def _plc_frame(self, t_ns: int, msg: can.Message) -> None:
        host = self._host
        before = (host.state, host.fault)
        if not host.take(msg):
            return
        if (host.state, host.fault) != before:
            text = f"{before[0].name} -> {host.state.name}"
            if host.fault:
                text += f": {fault_name(host.fault)} ({fault_text(host.fault)})"
            self.log.plc_event(t_ns, text, 4 if host.fault else 2)
            self.log.plc_state(t_ns, host.state.name, fault_name(host.fault))
        shot = self._shot
        if shot and shot not in self._reported and (report := host.report(shot)) is not None:
            self._reported.add(shot)
            self.log.shot_report(t_ns, {"shot": shot, **report, **self._truth})
            self.log.flush()  # one chunk a shot, as a session's log

    def _request(self, t_ns: int, msg: can.Message) -> None:
        try:
            sig = self._db.get_message_by_frame_id(msg.arbitration_id).decode(
                bytes(msg.data), decode_choices=False)
        except ValueError:
            return
        self._shot = int(sig["ShotId"])
        self._reported.discard(self._shot)
        self._host.reports.pop(self._shot, None)
        self._truth = {}
        self.log.shot_request(t_ns, {"shot": self._shot,
                                     "location_mm": float(sig["Location_mm"]),
                                     "swing_speed_mps": float(sig["SwingSpeed_mps"]),
                                     "pitch_speed_mps": float(sig["PitchSpeed_mps"])})

    def _impact(self, hit: Hit) -> None:
        r = hit.result
        self._truth = {"true_location_mm": hit.contact.location_m * 1e3,
                       "true_swing_speed_mps": hit.swing_speed_m_s,
                       "true_pitch_speed_mps": hit.pitch_speed_m_s,
                       "true_hit_speed_mps": None if r is None else r.hit_speed_m_s}
        if r is not None:
            self.log.solver_result(hit.contact.t_ns, r.as_dict(), r.t_s, r.force_N,
                                   r.pivot_reaction_N)

    # -- closing -----------------------------------------------------------------------

    def close(self, interrupted: BaseException | None = None) -> None:
        """Stop the writer, write what is left in time order, finish the file."""
        self._stop.set()
        self._thread.join()
        sys.setswitchinterval(self._previous_interval)
        try:
            self._take()
            self._write(1 << 62)
        finally:
            self.log.close(interrupted=interrupted or self.error)
