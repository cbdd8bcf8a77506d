"""The sequence's states, modes and host commands; their numbers are the DBC's (its HOST frames)."""

from __future__ import annotations

from enum import IntEnum


class State(IntEnum):
    """PackML-like states of the test sequence (PlcStatus.State)."""

    STOPPED = 0
    RESETTING = 1
    IDLE = 2
    STARTING = 3  # prepare: wheels, pressure, positioner, bat home, guard closed
    READY = 4
    FIRE = 5
    SWING = 6
    BRAKE = 7
    RETURN = 8
    COMPLETE = 9
    ABORTING = 10
    ABORTED = 11
    JOG = 12
    HOMING = 13


class Mode(IntEnum):
    """What a start command runs (HostCommand.Mode)."""

    AUTO = 0  # a full shot
    DRY_SWING = 1  # swing, no ball
    PITCH_ONLY = 2  # ball into the catcher, no swing
    HOME = 3  # bring the bat home


class Command(IntEnum):
    """Host commands (HostCommand.Command)."""

    NONE = 0
    START = 1
    STOP = 2
    RESET = 3
    ESTOP = 4
    JOG = 5
    ZERO = 6
    SPAN = 7


MOVING = frozenset({State.STARTING, State.READY, State.FIRE, State.SWING, State.BRAKE, State.RETURN,
                    State.JOG, State.HOMING})
