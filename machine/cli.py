"""The `batrig` command line: what a lab technician types.

Each command module defines its click commands; this module gathers them under one
group and turns a user's mistake into one line on stderr and exit status 2.
"""

from __future__ import annotations

import importlib
import sys

import click

from plc.errors import PlcError
from solver.errors import BatrigError

# Each command: the module that defines it and its name there. A command's module is
# imported when the command runs (or is listed by --help): `batrig plc` must be ready at
# its epoch, and importing every command's module (scipy, numba: ~6 s on a loaded 2-core
# machine) would take most of that.
COMMANDS = {
    "bat": ("cli_bats", "bat"),
    "bend": ("cli_bats", "bend"),
    "demo": ("cli_bats", "demo"),
    "impact": ("cli_impact", "impact"),
    "wall": ("cli_impact", "wall"),
    "fit-ball": ("cli_impact", "fit_ball_command"),
    "machine": ("cli_hil", "machine_group"),  # cli_machine's group, with cli_hil's `run`
    "plc": ("cli_plc", "plc_command"),
    "session": ("cli_session", "session_command"),
    "study": ("cli_study", "study"),
    "log": ("cli_log", "log"),
    "replay": ("cli_replay", "replay_command"),
    "host": ("cli_hil", "host_command"),
}


class LazyGroup(click.Group):
    """A click group whose commands are imported on first use."""

    def list_commands(self, ctx: click.Context) -> list[str]:
        """Every command's name, in the order above."""
        return list(COMMANDS)

    def get_command(self, ctx: click.Context, cmd_name: str) -> click.Command | None:
        """The command of that name, its module imported now; None if there is none."""
        entry = COMMANDS.get(cmd_name)
        if entry is None:
            return None
        return getattr(importlib.import_module(f"{__package__}.{entry[0]}"), entry[1])


@click.group(cls=LazyGroup, context_settings={"help_option_names": ["-h", "--help"]})
def cli() -> None:
    """batrig: a virtual bat-testing machine (Smith, Shenoy & Axtell 2001)."""


def main(argv: list[str] | None = None) -> None:
    """Entry point: run the CLI; a user's mistake is one line on stderr and exit status 2."""
    try:
        cli.main(args=argv, prog_name="batrig", standalone_mode=False)
    except click.exceptions.Exit as exc:
        sys.exit(exc.exit_code)
    except click.UsageError as exc:
        click.echo(f"batrig: error: {exc.format_message()}", err=True)
        sys.exit(2)
    except click.ClickException as exc:
        click.echo(f"batrig: error: {exc.format_message()}", err=True)
        sys.exit(exc.exit_code)
    except click.Abort:
        click.echo("batrig: aborted", err=True)
        sys.exit(130)
    except (BatrigError, PlcError) as exc:
        click.echo(f"batrig: error: {exc}", err=True)
        sys.exit(2)
