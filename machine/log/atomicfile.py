"""Files written whole or not at all: into a side file, renamed over the target at the end."""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from pathlib import Path

from .topics import LogError


@contextlib.contextmanager
def replaced_when_done(out: Path, part: Path) -> Iterator[Path]:
    """Yield `part` to write; rename it to `out` if the block ends cleanly, else remove it.

    :raises LogError: an OSError on the way, in one line naming `out`.
    """
    try:
        yield part
        os.replace(part, out)
    except OSError as exc:
        part.unlink(missing_ok=True)
        raise LogError(f"cannot write {out}: {exc.strerror}") from exc
    except BaseException:
        part.unlink(missing_ok=True)
        raise
