"""The solver's exceptions: one base, a few situations a user can cause."""


class BatrigError(Exception):
    """Base of every error the solver raises on purpose.

    Its text is one line: a control character that came with the input (a TOML key
    holding a newline, say) is shown escaped, as Python writes it.
    """

    def __str__(self) -> str:
        text = super().__str__()
        return text if text.isprintable() else "".join(
            c if c.isprintable() else repr(c)[1:-1] for c in text)


class ModelError(BatrigError, ValueError):
    """A model file or value is invalid: a missing, negative or out-of-range field."""


class CatalogueError(BatrigError, LookupError):
    """A bat, ball or material name is neither in the catalogue nor a readable file."""


class SolverError(BatrigError, RuntimeError):
    """The solver could not produce a trustworthy number (e.g. an inverted element)."""
