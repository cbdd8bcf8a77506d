"""Opening a CAN bus by python-can interface and channel, its failure as one clear line."""

from __future__ import annotations

import can

from solver.errors import BatrigError


def open_bus(interface: str, channel: str, bitrate: int | None) -> can.BusABC:
    """A python-can bus, or one clear BatrigError naming what could not be opened."""
    kwargs: dict[str, object] = {} if bitrate is None else {"bitrate": bitrate}
    if interface == "udp_multicast" and channel.count(":") == 1:
        # GROUP:PORT: separate HIL runs on one host need their own port, as sockets bound
        # to one port receive every group joined on it.
        channel, port = channel.split(":")
        if not port.isdigit():
            raise BatrigError(f"udp_multicast channel port '{port}' must be a number")
        kwargs["port"] = int(port)
    try:
        return can.Bus(interface=interface, channel=channel, **kwargs)
    except (can.CanError, OSError, ValueError, ImportError, KeyError) as exc:
        known = ", ".join(sorted(can.interfaces.VALID_INTERFACES))
        why = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        if isinstance(exc, can.CanInterfaceNotImplementedError) or interface not in (
            can.interfaces.VALID_INTERFACES
        ):
            raise BatrigError(
                f"CAN interface '{interface}' is not available ({why}); known: {known}"
            ) from exc
        raise BatrigError(f"cannot open CAN bus {interface}:{channel} ({why})") from exc
