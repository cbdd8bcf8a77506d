"""Where numba keeps batrig's compiled kernels: a folder named by the kernels' sources.

numba reuses a cached kernel while the decorated function's own file is unchanged; it does
not look at the files that function calls into. `run_impact` inlines `element_update` from
another module, the plant's `advance_quiet` the drive's and the pitcher's kernels, the
sampling kernel a constant of plc.packing: after an edit of only the callee, the cache keeps
serving the old machine code. That happened here: a golden file was written from a stale
`run_impact` that a clean checkout does not reproduce (1 ulp in the hit speed). So the cache
folder is named by a SHA-256 of every module that uses numba and of the project modules
those import; any change to them compiles afresh. A NUMBA_CACHE_DIR set by the user is left
alone.

numba's cache index does not record its code-generation settings either: a kernel compiled
under NUMBA_BOUNDSCHECK=1 (a developer's check) was served to every later process, and
moved the golden session's hit speed by 2 ulp. So the NUMBA_* settings in the environment,
but for the cache's own, name the folder too (none set: the sources' digest alone).
"""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Iterable
from pathlib import Path

# Source versions whose compiled kernels stay on disk: a developer's recent edits, across
# the git worktrees one works in at once (a full set is ~20 MB; 6 was found too few with four
# worktrees editing solver/, which then recompiled kernels for ~10 s each time).
KEEP = 12
# `from .x import a, b`: the dots, the module, the names (re and hashlib are imported where
# they are used: a process that never loads numba, the CLI's help, pays for neither).
_IMPORT = r"^\s*from\s+(\.*)([\w.]*)\s+import\s+([\w, ()]+)"
PACKAGES = ("solver", "machine", "plc")  # the project's own top-level packages
MARK = "BATRIG_NUMBA_CACHE_DIR"  # the NUMBA_CACHE_DIR batrig set (child processes inherit it)
# NUMBA_* variables that do not change compiled code: where the cache is, and its tracing.
_NOT_CODEGEN = frozenset({"NUMBA_CACHE_DIR", "NUMBA_DEBUG_CACHE"})
_roots: list[str] = []


def user_cache_root() -> Path:
    """The user's cache folder for batrig (XDG on Linux, the OS's folder elsewhere)."""
    if sys.platform == "win32":
        base = Path(os.environ.get("LOCALAPPDATA", Path.home() / "AppData" / "Local"))
    elif sys.platform == "darwin":
        base = Path.home() / "Library" / "Caches"
    else:
        base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return base / "batrig"


def _module_file(top: str, parts: list[str]) -> str | None:
    """The .py file of a dotted module under the project's top folder, if there is one."""
    stem = os.path.join(top, *parts)
    for path in (stem + ".py", os.path.join(stem, "__init__.py")):
        if os.path.isfile(path):
            return path
    return None


def _imports(path: str, text: str, top: str) -> list[str]:
    """The project modules a file imports from (relative, or by the project's package names)."""
    import re

    found = []
    package = os.path.relpath(os.path.dirname(path), top).split(os.sep)
    for dots, name, what in re.findall(_IMPORT, text, re.MULTILINE):
        if dots:
            base = package[: len(package) - (len(dots) - 1)]
        elif name.split(".")[0] in PACKAGES:
            base = []
        else:
            continue
        parts = base + [p for p in name.split(".") if p]
        module = _module_file(top, parts)
        if module is not None:
            found.append(module)
        if module is None or module.endswith("__init__.py"):
            # `from . import drive_kernel as dk`: the names are modules themselves.
            for item in re.split(r"[,\s()]+", what):
                sub = _module_file(top, parts + [item]) if item.isidentifier() else None
                if sub is not None:
                    found.append(sub)
    return found


def kernel_sources(roots: Iterable[Path | str]) -> dict[str, bytes]:
    """{path: text} of the modules under roots that compile numba kernels and of the project
    modules those import (the callees, and the constants a kernel freezes when it compiles)."""
    roots = [os.path.abspath(r) for r in roots]
    top = os.path.dirname(roots[0])
    texts: dict[str, bytes] = {}
    for root in roots:
        for folder, dirs, files in os.walk(root):
            dirs[:] = [d for d in dirs if d != "__pycache__"]
            for name in files:
                if name.endswith(".py"):
                    path = os.path.join(folder, name)
                    with open(path, "rb") as fh:
                        data = fh.read()
                    if b"njit" in data or b"numba.jit" in data:
                        texts[path] = data
    for path, data in list(texts.items()):
        for dep in _imports(path, data.decode("utf-8", "replace"), top):
            if dep not in texts:
                with open(dep, "rb") as fh:
                    texts[dep] = fh.read()
    return texts


def sources_digest(roots: Iterable[Path | str]) -> str:
    """SHA-256 (hex) of kernel_sources(roots), each named by its path from the project's top."""
    roots = [os.path.abspath(r) for r in roots]
    top = os.path.dirname(roots[0])
    texts = kernel_sources(roots)
    import hashlib

    digest = hashlib.sha256()
    for path in sorted(texts):
        digest.update(os.path.relpath(path, top).encode() + b"\0" + texts[path] + b"\0")
    return digest.hexdigest()


def codegen_settings(environ: dict[str, str] | None = None) -> str:
    """The NUMBA_* settings of environ (default: this process's) that may change compiled
    code, as sorted 'NAME=value' lines; '' if none is set."""
    environ = os.environ if environ is None else environ
    return "\n".join(sorted(f"{k}={v}" for k, v in environ.items()
                            if k.startswith("NUMBA_") and k not in _NOT_CODEGEN))


def folder_name(roots: Iterable[Path | str], environ: dict[str, str] | None = None) -> str:
    """The cache folder's name for the kernels under roots compiled under environ's numba
    settings: the sources' digest, hashed with the settings if any is set."""
    digest = sources_digest(roots)
    settings = codegen_settings(environ)
    if settings:
        import hashlib

        digest = hashlib.sha256(f"{digest}\n{settings}".encode()).hexdigest()
    return digest[:20]


def _prune(root: Path, current: Path) -> None:
    """Remove all but the KEEP most recently used source versions' folders."""
    with contextlib.suppress(OSError):
        if sum(1 for p in root.iterdir()) <= KEEP:
            return
        import shutil

        folders = sorted((p for p in root.iterdir() if p.is_dir() and p != current),
                         key=lambda p: p.stat().st_mtime, reverse=True)
        for old in folders[KEEP - 1:]:
            shutil.rmtree(old, ignore_errors=True)


def _apply() -> None:
    """Set NUMBA_CACHE_DIR (and numba's config, if loaded) to the folder of the registered
    roots' kernels, unless the user set it."""
    env = os.environ.get("NUMBA_CACHE_DIR")
    if env and env != os.environ.get(MARK):
        return
    root = user_cache_root() / "numba"
    try:
        # This runs inside `import numba`: an unreadable source must not break that import.
        folder = root / folder_name(_roots)
        folder.mkdir(parents=True, exist_ok=True)
        os.utime(folder)
    except OSError:
        return  # no readable sources or writable folder: numba's own default serves
    _prune(root, folder)
    os.environ["NUMBA_CACHE_DIR"] = os.environ[MARK] = str(folder)
    numba_config = sys.modules.get("numba.core.config")
    if numba_config is not None:
        # numba reads the variable when it loads; kernels decorated from now on use this.
        numba_config.CACHE_DIR = str(folder)


class _BeforeNumba:
    """A meta-path finder that finds nothing: it keys the cache when numba is first imported,
    so that a process that never compiles (the CLI's help, a log tool) reads no sources."""

    def find_spec(self, name: str, path: object = None, target: object = None) -> None:
        """Key the cache if `name` is numba; leave the finding to the other finders."""
        if name == "numba":
            with contextlib.suppress(ValueError):
                sys.meta_path.remove(self)
            _apply()


_HOOK = _BeforeNumba()


def key_cache_by_sources(*roots: Path | str) -> None:
    """Have numba cache the kernels under roots (and under those registered before) in a
    folder named by their sources, from numba's first import on (now, if it is loaded)."""
    _roots.extend(p for p in (os.path.abspath(r) for r in roots) if p not in _roots)
    if "numba" in sys.modules:
        _apply()
    elif _HOOK not in sys.meta_path:
        sys.meta_path.insert(0, _HOOK)
