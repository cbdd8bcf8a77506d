"""Real-time scheduling for a process on the wall clock: ask, report what was granted, undo.

A cyclic loop that sleeps to its deadlines wakes late when the scheduler gives the core to
someone else first. SCHED_FIFO at a modest priority (above every normal process, below
the kernel's own threads at 50 and up) lets it preempt them on waking; without the
privilege for it, a lower nice value is the next best thing; without that either, the
process runs as it was. SCHED_RESET_ON_FORK keeps child processes out of it. The loop
must sleep (never spin): a SCHED_FIFO thread that spins starves its core.

Used by `batrig plc`, and by the machine's and the host's processes for their own loops.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import asdict, dataclass

RT_PRIORITY = 10  # of 1..99: above SCHED_OTHER, well below the kernel's IRQ threads (50)
NICE = -10  # the fallback: ahead of normal processes (0) in CFS's share


@dataclass(frozen=True)
class Granted:
    """What the OS gave: scheduling policy, its priority, the nice value, and why."""

    requested: bool
    policy: str  # "SCHED_FIFO", "SCHED_RR" or "SCHED_OTHER"
    priority: int  # real-time priority (0 under SCHED_OTHER)
    nice: int
    note: str  # what was refused, or "" when everything asked was granted

    def as_dict(self) -> dict[str, object]:
        """For a JSON report."""
        return asdict(self)


_NAMES = {getattr(os, n): n for n in ("SCHED_OTHER", "SCHED_FIFO", "SCHED_RR", "SCHED_BATCH",
                                     "SCHED_IDLE") if hasattr(os, n)}


def _current(requested: bool, note: str) -> Granted:
    policy = os.sched_getscheduler(0) & ~getattr(os, "SCHED_RESET_ON_FORK", 0)
    prio = os.sched_getparam(0).sched_priority
    return Granted(requested, _NAMES.get(policy, str(policy)), prio,
                   os.getpriority(os.PRIO_PROCESS, 0), note)


def request(policy: str = "SCHED_FIFO", priority: int = RT_PRIORITY,
            nice: int = NICE) -> Granted:
    """Ask for a real-time policy (or, refused, a lower nice value) for this process."""
    if policy not in ("SCHED_FIFO", "SCHED_RR"):
        raise ValueError(f"real-time policy '{policy}' is not SCHED_FIFO or SCHED_RR")
    if not hasattr(os, "sched_setscheduler"):
        return Granted(True, "unknown", 0, 0, "no sched_setscheduler on this OS")
    flags = getattr(os, "SCHED_RESET_ON_FORK", 0)
    try:
        os.sched_setscheduler(0, getattr(os, policy) | flags, os.sched_param(priority))
        return _current(True, "")
    except OSError as exc:
        refused = f"{policy} {priority} refused ({exc.strerror})"
    try:
        if os.getpriority(os.PRIO_PROCESS, 0) > nice:
            os.setpriority(os.PRIO_PROCESS, 0, nice)
        return _current(True, refused)
    except OSError as exc:
        return _current(True, f"{refused}; nice {nice} refused ({exc.strerror})")


@contextmanager
def realtime(enabled: bool = True, policy: str = "SCHED_FIFO", priority: int = RT_PRIORITY,
             nice: int = NICE) -> Iterator[Granted]:
    """request() for the duration of a with block (enabled=False: ask nothing), then undo."""
    if not hasattr(os, "sched_setscheduler"):
        yield Granted(enabled, "unknown", 0, 0, "no sched_setscheduler on this OS")
        return
    if not enabled:
        yield _current(False, "not asked (--no-rt)")
        return
    before = (os.sched_getscheduler(0), os.sched_getparam(0), os.getpriority(os.PRIO_PROCESS, 0))
    try:
        yield request(policy, priority, nice)
    finally:
        try:
            os.sched_setscheduler(0, before[0], before[1])
            os.setpriority(os.PRIO_PROCESS, 0, before[2])
        except OSError:  # raising a nice value back may need the privilege we lacked
            pass
