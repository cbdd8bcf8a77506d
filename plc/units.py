"""The PLC's unit factors: its clock counts integer nanoseconds (plc may not import machine's)."""

US_NS = 1_000  # ns in a microsecond (the DBC's timestamps and action times are in us)
MS_NS = 1_000_000  # ns in a millisecond (scan times, timers)
S_NS = 1_000_000_000  # ns in a second
