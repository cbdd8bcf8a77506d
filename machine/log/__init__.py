"""The session log: one MCAP file per session, written, read back, recovered."""

from typing import TYPE_CHECKING

from machine import lazy_face

if TYPE_CHECKING:
    from .canio import McapReader
    from .read import (
        export_topic,
        iter_frames,
        iter_messages,
        iter_timed_frames,
        log_info,
        read_attachments,
    )
    from .recover import recover
    from .topics import LogError
    from .writer import SessionLog

_NAMES = {
    "LogError": "topics",
    "McapReader": "canio",
    "SessionLog": "writer",
    "export_topic": "read",
    "iter_frames": "read",
    "iter_messages": "read",
    "iter_timed_frames": "read",
    "log_info": "read",
    "read_attachments": "read",
    "recover": "recover",
}
__all__ = [
    "LogError",
    "McapReader",
    "SessionLog",
    "export_topic",
    "iter_frames",
    "iter_messages",
    "iter_timed_frames",
    "log_info",
    "read_attachments",
    "recover",
]
__getattr__, __dir__ = lazy_face(__name__, _NAMES)
