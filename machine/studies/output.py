"""A study's result, and writing it: NAME.csv (tidy), NAME.json (data + derived), NAME.png.

Every file is written to a temporary name and renamed, so a folder never holds half a file.
matplotlib is loaded only to render a figure: a study from the cache brings its PNG.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from plc.atomicfile import open_replacing

from .errors import StudyError

if TYPE_CHECKING:
    from matplotlib.figure import Figure


@dataclass(frozen=True)
class Check:
    """One row of the report: the paper's statement, its figure, batrig's, the difference.

    reproduced: True/False against the criterion written in `what`; None where the paper
    gives nothing to compare with (a figure without numbers in the text).
    """

    what: str
    paper: str
    batrig: str
    difference: str
    reproduced: bool | None


@dataclass
class StudyOutput:
    """Everything a study produced; rows are tidy (one dict per point, same keys); the plot
    as a matplotlib figure (or the call that makes it: a study's figure is made where it is
    drawn, off the thread that feeds the workers), or already rendered as PNG bytes (png
    wins if both)."""

    name: str
    title: str
    conditions: dict[str, Any]
    rows: list[dict[str, Any]]
    derived: dict[str, Any]
    checks: list[Check]
    notes: list[str] = field(default_factory=list)
    figure: Figure | Callable[[], Figure] | None = None
    png: bytes | None = None

    def made_figure(self) -> Figure | None:
        """The figure, made now if the study gave the call that makes it."""
        return self.figure() if callable(self.figure) else self.figure

    @property
    def has_plot(self) -> bool:
        """True if the study has a plot (a figure or its PNG)."""
        return self.png is not None or self.figure is not None

    def as_json(self, rows: bool = True) -> dict[str, Any]:
        """The content of NAME.json (without its rows if not `rows`: a summary)."""
        doc = {
            "study": self.name,
            "title": self.title,
            "conditions": self.conditions,
            "derived": self.derived,
            "checks": [dataclasses.asdict(c) for c in self.checks],
            "notes": self.notes,
        }
        return _clean({**doc, "rows": self.rows} if rows else doc)


def _clean(value: Any) -> Any:
    """JSON-safe: NaN and infinities become None, tuples lists, numpy scalars Python ones."""
    if isinstance(value, dict):
        return {str(k): _clean(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_clean(v) for v in value]
    if hasattr(value, "item") and not isinstance(value, str):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _text(value: Any) -> Any:
    """A CSV cell: empty for None, floats (numpy's too) by the shortest exact repr."""
    if value is None:
        return ""
    return float.__repr__(float(value)) if isinstance(value, float) else value


def write_csv(rows: list[dict[str, Any]], path: Path) -> Path:
    """Tidy CSV: a header of every key (first-seen order), one line per row; floats exact."""
    columns: list[str] = []
    for row in rows:
        columns.extend(k for k in row if k not in columns)
    with open_replacing(path, "w", newline="", error=StudyError) as fh:
        out = csv.writer(fh)
        out.writerow(columns)
        for row in rows:
            out.writerow([_text(row.get(c)) for c in columns])
    return path


def write_study(result: StudyOutput, folder: Path) -> dict[str, Path]:
    """Write NAME.csv, NAME.json and NAME.png into folder; returns their paths by kind."""
    folder.mkdir(parents=True, exist_ok=True)
    paths = {"csv": write_csv(result.rows, folder / f"{result.name}.csv")}
    paths["json"] = folder / f"{result.name}.json"
    with open_replacing(paths["json"], "w", error=StudyError) as fh:
        fh.write(json.dumps(result.as_json(), indent=2) + "\n")
    png = result.png
    if png is None and result.figure is not None:
        from .plots import png_bytes

        png = png_bytes(result.made_figure())
    if png is not None:
        paths["png"] = folder / f"{result.name}.png"
        with open_replacing(paths["png"], "wb", error=StudyError) as fh:
            fh.write(png)
    return paths
