"""Field devices of the emulated machine: they see the plant and speak only CAN frames.

Each device implements the frames of its node in plc/batrig.dbc. The interface a session
uses: `before(t_ns)` (act on commands due before the plant steps), `observe(chunk)`
(sample what the plant did), `poll(t_ns) -> list[can.Message]` (frames on the bus by
t_ns), `handle(msg) -> bool` (a command frame for this device), `frame_rates()`.
"""

from typing import TYPE_CHECKING

from machine import lazy_face

if TYPE_CHECKING:
    from .base import Device, device_rng
    from .build import build_devices

_NAMES = {
    "Device": "base",
    "build_devices": "build",
    "device_rng": "base",
}
__all__ = [
    "Device",
    "build_devices",
    "device_rng",
]
__getattr__, __dir__ = lazy_face(__name__, _NAMES)
