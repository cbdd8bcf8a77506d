"""The controller package's exceptions (plc/ imports nothing of machine/ or solver/)."""


class PlcError(Exception):
    """Base of every error plc/ raises on purpose.

    Its text is one line: a control character that came with the input (a TOML key
    holding a newline, say) is shown escaped, as Python writes it.
    """

    def __str__(self) -> str:
        text = super().__str__()
        return text if text.isprintable() else "".join(
            c if c.isprintable() else repr(c)[1:-1] for c in text)


class PlcConfigError(PlcError, ValueError):
    """A PLC configuration file is unreadable, incomplete or inconsistent."""


class PlcNotReadyError(PlcError):
    """The real-time loop's set-up was not done when its epoch came."""
