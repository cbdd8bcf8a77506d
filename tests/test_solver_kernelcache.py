"""numba's cache folder follows every source a kernel depends on, not only its own file."""

from __future__ import annotations

from pathlib import Path

import pytest

from solver.kernelcache import folder_name, kernel_sources, sources_digest

KERNEL = ("from numba import njit\n"
          "from .consts import SCALE\n\n"
          "@njit(cache=True)\n"
          "def f(x):\n"
          "    return x * SCALE\n")
CONSTS = "SCALE = 2.0\n"  # no numba here: only the kernel's import ties it in
PLAIN = "def g():\n    return 1\n"


def _tree(tmp_path: Path, consts: str = CONSTS, plain: str = PLAIN) -> Path:
    pkg = tmp_path / "solver"
    pkg.mkdir(exist_ok=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "kernel.py").write_text(KERNEL)
    (pkg / "consts.py").write_text(consts)
    (pkg / "plain.py").write_text(plain)
    return pkg


def test_a_constant_of_another_module_changes_the_folder(tmp_path: Path) -> None:
    """Editing only the imported module's file (numba's own check misses it): a new digest."""
    before = sources_digest([_tree(tmp_path)])
    assert sources_digest([_tree(tmp_path, consts="SCALE = 3.0\n")]) != before


def test_a_module_without_kernels_leaves_the_folder(tmp_path: Path) -> None:
    """A module no kernel uses does not force a recompile of every kernel."""
    before = sources_digest([_tree(tmp_path)])
    assert sources_digest([_tree(tmp_path, plain=PLAIN + "# a comment\n")]) == before


def test_the_project_s_kernels_and_what_they_import_are_covered() -> None:
    """The real tree: run_impact's inlined element module, the plant kernel's callees and
    the plc constant the sampling kernel freezes are all in the digest."""
    top = Path(__file__).resolve().parent.parent
    names = {Path(p).relative_to(top).as_posix()
             for p in kernel_sources([top / "solver", top / "machine", top / "plc"])}
    assert {"solver/ballfe_kernels.py", "solver/ballfe_element.py", "solver/viscoelastic.py",
            "machine/plant/plant_kernel.py", "machine/plant/drive_kernel.py",
            "machine/plant/iso6358.py", "machine/devices/sampling_kernel.py",
            "plc/packing.py"} <= names
    assert "machine/cli/__init__.py" not in names


def test_numba_s_code_settings_name_the_folder_too(tmp_path: Path) -> None:
    """A kernel compiled with bounds checks is not served to a process without them (numba's
    index ignores the setting); the cache's own variables change nothing."""
    tree = [_tree(tmp_path)]
    plain = folder_name(tree, {})
    assert folder_name(tree, {"NUMBA_BOUNDSCHECK": "1"}) != plain
    assert folder_name(tree, {"NUMBA_OPT": "0"}) != folder_name(tree, {"NUMBA_BOUNDSCHECK": "1"})
    assert folder_name(tree, {"NUMBA_DEBUG_CACHE": "1", "NUMBA_CACHE_DIR": "/x", "HOME": "/"}) \
        == plain == sources_digest(tree)[:20]  # existing folders stay valid


# An impact's outputs as text, run by a fresh interpreter: `solver` imported first, so BLAS
# keeps to one thread as in every batrig process.
_IMPACT = ("import solver\n"
           "from solver.ball import load_ball\nfrom solver.bat import load_bat\n"
           "from solver.batimpact import bat_impact\n"
           "r = bat_impact(load_bat('ash'), load_ball('traditional'), 0.7, 22.0, 27.0,"
           " mesh='coarse')\n"
           "print(repr(r.hit_speed_m_s), repr(r.peak_force_N), r.force_N.tobytes().hex())\n")
_CALLEES = ("from solver.viscoelastic import maxwell_coefficients, maxwell_update,"
            " maxwell_dissipation_rate\n"
            "maxwell_coefficients(1.0, 1e-6); maxwell_update(0.1, 0.2, 0.3, 0.4)\n"
            "maxwell_dissipation_rate(0.1, 2.0, 1.0, 3.0)\n")


def _fresh_python(code: str, cache: Path) -> str:
    import os
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_")}
    env["XDG_CACHE_HOME"] = str(cache)
    env["LOCALAPPDATA"] = str(cache)
    done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                          text=True, timeout=600, check=True)
    return done.stdout


def test_the_maxwell_helpers_are_never_loaded_from_the_cache() -> None:
    """Their dispatchers cache nothing: a caller is always compiled against a fresh compile
    of them, never against copies loaded from the cache."""
    from solver import viscoelastic

    for name in viscoelastic.CALLEES_UNCACHED:
        assert type(getattr(viscoelastic, name)._cache).__name__ == "NullCache", name


@pytest.mark.slow
def test_an_impact_does_not_depend_on_what_the_cache_held_before(tmp_path: Path) -> None:
    """An impact compiled after its callees were cached alone equals one compiled at once.

    With the Maxwell helpers cached, element_update compiled in a later process came out
    as other machine code and gave impacts 1-2 ulp off; three cold compiles (~1 min)."""
    at_once = _fresh_python(_IMPACT, tmp_path / "a")
    _fresh_python(_CALLEES, tmp_path / "b")
    after_callees = _fresh_python(_IMPACT, tmp_path / "b")
    assert after_callees == at_once
