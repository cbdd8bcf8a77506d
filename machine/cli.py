"""The `batrig` command line: what a lab technician types.

Each command module defines its click commands; this module gathers them under one
group and turns a user's mistake into one line on stderr and exit status 2.
"""

from __future__ import annotations

import sys

import click

from plc.errors import PlcError
from solver.errors import BatrigError

from . import (
    cli_bats,
    cli_hil,
    cli_impact,
    cli_log,
    cli_machine,
    cli_plc,
    cli_replay,
    cli_session,
    cli_study,
    cli_surface,  # noqa: F401 - registers `machine surface`
)


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
def cli() -> None:
    """batrig: a virtual bat-testing machine (Smith, Shenoy & Axtell 2001)."""


for command in (
    cli_bats.bat,
    cli_bats.bend,
    cli_bats.demo,
    cli_impact.impact,
    cli_impact.wall,
    cli_impact.fit_ball_command,
    cli_machine.machine,
    cli_plc.plc_command,
    cli_session.session_command,
    cli_study.study,
    cli_log.log,
    cli_replay.replay_command,
    cli_hil.host_command,
):
    cli.add_command(command)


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
