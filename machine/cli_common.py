"""Pieces shared by the CLI's command modules: console, JSON output, units."""

from __future__ import annotations

import json
import sys
from typing import Any

import click
from rich.console import Console

from .units import MPH_PER_MPS

__all__ = ["MPH_PER_MPS", "console", "emit_json"]



def console() -> Console:
    """A rich console; 120 columns when the output is not a terminal."""
    # A pipe or a CI log has no width; rich would fold the tables to 80 columns.
    return Console(highlight=False, width=None if sys.stdout.isatty() else 120)


def emit_json(data: Any) -> None:
    """Print data as indented JSON on stdout."""
    click.echo(json.dumps(data, indent=2))
