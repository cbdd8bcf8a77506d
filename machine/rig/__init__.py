"""The machine as its bus sees it: plant and devices, frames out, commands in."""

from typing import TYPE_CHECKING

from machine import lazy_face

if TYPE_CHECKING:
    from .buses import open_bus
    from .busload import BusLoad, bus_load, check_bus_load
    from .faults import Fault, FaultInjector, parse_fault
    from .host import HostClient
    from .lockstep_bus import LockstepBus
    from .rig import Rig
    from .step import MachineStep

_NAMES = {
    "BusLoad": "busload",
    "Fault": "faults",
    "FaultInjector": "faults",
    "HostClient": "host",
    "LockstepBus": "lockstep_bus",
    "MachineStep": "step",
    "Rig": "rig",
    "bus_load": "busload",
    "check_bus_load": "busload",
    "open_bus": "buses",
    "parse_fault": "faults",
}
__all__ = [
    "BusLoad",
    "Fault",
    "FaultInjector",
    "HostClient",
    "LockstepBus",
    "MachineStep",
    "Rig",
    "bus_load",
    "check_bus_load",
    "open_bus",
    "parse_fault",
]
__getattr__, __dir__ = lazy_face(__name__, _NAMES)
