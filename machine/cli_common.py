"""Pieces shared by the CLI's command modules: console, JSON output, units, lazy groups."""

from __future__ import annotations

import importlib
import json
import sys
from typing import Any, NamedTuple

import click
from click.utils import make_default_short_help
from rich.console import Console

from .units import MPH_PER_MPS

__all__ = ["MPH_PER_MPS", "LazyCommand", "LazyGroup", "console", "emit_json", "load_command"]



def console() -> Console:
    """A rich console; 120 columns when the output is not a terminal."""
    # A pipe or a CI log has no width; rich would fold the tables to 80 columns.
    return Console(highlight=False, width=None if sys.stdout.isatty() else 120)


def emit_json(data: Any) -> None:
    """Print data as indented JSON on stdout."""
    click.echo(json.dumps(data, indent=2))


class LazyCommand(NamedTuple):
    """A command the root knows by name: where it lives (`module:attr`), its one-line help,
    and commands of other modules it gathers when it is a group (`module:attr` each)."""

    target: str
    short_help: str
    extra: tuple[str, ...] = ()


def load_command(target: str) -> click.Command:
    """The click command at `module:attr`, its module imported now."""
    module_name, attr = target.split(":")
    return getattr(importlib.import_module(module_name), attr)


class LazyGroup(click.Group):
    """A click group that imports a command's module only when the command is run or its
    own help is shown (click's documented lazy-loading pattern).

    The group's own help lists each command from its stored one-line help, so that
    `batrig --help` imports none of the numerical libraries the commands use.
    """

    def __init__(self, *args: Any, lazy: dict[str, LazyCommand] | None = None,
                 **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.lazy = dict(lazy or {})

    def list_commands(self, ctx: click.Context) -> list[str]:
        """Every command's name, loaded or not, sorted."""
        return sorted({*super().list_commands(ctx), *self.lazy})

    def get_command(self, ctx: click.Context, cmd_name: str) -> click.Command | None:
        """The command `cmd_name`, its module (and those of the commands it gathers) imported."""
        if cmd_name in self.lazy and cmd_name not in self.commands:
            entry = self.lazy[cmd_name]
            command = load_command(entry.target)
            if entry.extra:
                assert isinstance(command, click.Group), entry.target
                for target in entry.extra:
                    command.add_command(load_command(target))
            self.add_command(command, cmd_name)
        return super().get_command(ctx, cmd_name)

    def format_commands(self, ctx: click.Context, formatter: click.HelpFormatter) -> None:
        """The command list of the help page, from the stored one-line helps."""
        names = [n for n in self.list_commands(ctx)
                 if n in self.lazy or not self.commands[n].hidden]
        if not names:
            return
        # As click's own: each help cut to one line beside the longest name.
        limit = formatter.width - 6 - max(len(n) for n in names)
        rows = [(n, make_default_short_help(self.lazy[n].short_help, limit)
                 if n not in self.commands else self.commands[n].get_short_help_str(limit))
                for n in names]
        with formatter.section("Commands"):
            formatter.write_dl(rows)
