"""Test sessions: calibration, lockstep and real-time runs, protocols, replay, the recorder."""

from typing import TYPE_CHECKING

from machine import lazy_face

if TYPE_CHECKING:
    from .calibrate import calibrate, plc_config
    from .protocols import certify, sweep
    from .realtime import run_host, run_machine
    from .recorder import SessionRecorder, open_session_log
    from .replay import replay
    from .run import SessionRequest, prepare_session, run_session
    from .session import Session, ShotOutcome, ShotPlan

_NAMES = {
    "Session": "session",
    "SessionRecorder": "recorder",
    "SessionRequest": "run",
    "ShotOutcome": "session",
    "ShotPlan": "session",
    "calibrate": "calibrate",
    "certify": "protocols",
    "open_session_log": "recorder",
    "plc_config": "calibrate",
    "prepare_session": "run",
    "replay": "replay",
    "run_host": "realtime",
    "run_machine": "realtime",
    "run_session": "run",
    "sweep": "protocols",
}
__all__ = [
    "Session",
    "SessionRecorder",
    "SessionRequest",
    "ShotOutcome",
    "ShotPlan",
    "calibrate",
    "certify",
    "open_session_log",
    "plc_config",
    "prepare_session",
    "replay",
    "run_host",
    "run_machine",
    "run_session",
    "sweep",
]
__getattr__, __dir__ = lazy_face(__name__, _NAMES)
