"""The faster solver computes what the solver before issue 14's speed work computed.

tests/golden/impacts_before_speedup.json was written by tools/impact_golden.py --write from
the old main (bat and wall impacts over bats, locations, speeds and meshes), and rewritten
twice, from the commits that kept round-off from switching bulk viscosity into the stable
step and from cutting the step (its "history" says why and by how much). Before those, a
1-ulp change of the mesh moved hit speed by up to 1e-5 and the steps by 1.5 %, so no
reordering could be held to 1e-6; after them, by 1e-13 and no step. Reordered or
fused floating-point work and a different (banded) eigen-solver move results only by
round-off amplified through the run, so everything is held to 1e-6 relative: the issue's
bound for hit speed and omega, and it holds for the impulse, peak force, pivot reaction and
peak stress too. The number of steps is an integer outcome of the same arithmetic and
must be equal. The cases run at the step the file was written at (tssfac 0.85,
tools/impact_golden.WRITTEN_TSSFAC): the default step's rise to 1.2 changes the
discretisation, not the arithmetic, and tests/test_solver_step.py bounds what it moves.
"""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
RTOL = 1e-6  # issue 14: "within 1e-6 relative in hit speed and omega"


def _golden_tool():
    spec = importlib.util.spec_from_file_location("impact_golden",
                                                  REPO / "tools" / "impact_golden.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


TOOL = _golden_tool()
ROWS = json.loads(TOOL.GOLDEN.read_text())["rows"]


def _name(row: dict) -> str:
    c = row["case"]
    if c["kind"] == "wall":
        return f"wall-{c['speed']:g}-{c['mesh']}"
    return f"{c['bat']}-{c['location_mm']:g}-{c['swing']:g}-{c['pitch']:g}-{c['mesh']}"


def test_golden_covers_the_stated_cases() -> None:
    """The file holds exactly today's case list (a changed list needs a new --write)."""
    assert [r["case"] for r in ROWS] == TOOL.cases()


@pytest.mark.parametrize("row", ROWS, ids=_name)
def test_impact_unchanged(row: dict) -> None:
    """Every guarded quantity within RTOL of the old code; steps equal."""
    new = TOOL.run_case(row["case"])
    old = row["result"]
    assert new["steps"] == old["steps"]
    for q in TOOL.QUANTITIES:
        assert TOOL.relative_change(old[q], new[q]) <= RTOL, (q, old[q], new[q])
