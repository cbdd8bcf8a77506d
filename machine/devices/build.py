"""Building the machine's field devices from its configuration (one device per CAN node)."""

from __future__ import annotations

import math

import can
import numpy as np

from plc import fieldbus

from ..config.devices import AnalogSpec, CurtainSpec, GateSpec, StatusSpec, SwitchSpec
from ..config.drive import BAR
from ..config.machine import BusConfig, MachineConfig
from ..config.pitch import RPM
from ..plant import drive_kernel as k
from ..plant import pitcher_kernel as pk
from ..plant.plant import Plant
from .actuators import FeedNode, SafetyNode, ValveNode, WheelNode
from .base import Device, device_rng
from .gates import GateTerminal
from .sampled import (
    SampledSensor,
    SensorBank,
    Slot,
    constant,
    drive_column,
    pitcher_column,
)
from .switches import SwitchTerminal


class RegulatorNode(SampledSensor):
    """Node REGULATOR: takes the setpoint (clamped to its maximum) and reports its output."""

    clamped = False

    def handle(self, msg: can.Message) -> bool:
        if msg.arbitration_id != fieldbus.message("RegulatorCmd").frame_id:
            return False
        d = self.command("RegulatorCmd", msg)
        if d is None:
            return True
        want = float(d["Setpoint_bar"]) * BAR
        top = self.plant.machine.drive.supply.max_pa_g
        self.clamped = want > top
        self.plant.drive.set_pressure(min(want, top))
        return True


class PositionerNode(SampledSensor):
    """Node POSITIONER: moves the pitcher to the target location and reports its position."""

    def handle(self, msg: can.Message) -> bool:
        if msg.arbitration_id != fieldbus.message("PositionerCmd").frame_id:
            return False
        d = self.command("PositionerCmd", msg)
        if d is None:
            return True
        if d["Enable"]:
            self.plant.positioner.move_to(float(d["Target_mm"]) * 1e-3)
        return True


def _torque(plant: Plant, rng: np.random.Generator, bus: BusConfig, common: dict) -> Device:
    return SampledSensor(plant, rng, bus.bitrate, bus.heartbeat_s, node="TORQUE",
                         frame="TorqueSamples", sources=[drive_column(k.C_TCELL)],
                         slots=[Slot(f"Torque{i}", f"Sat{i}", 0, i) for i in range(4)],
                         samples_per_frame=4, **common)


def _angle(plant: Plant, rng: np.random.Generator, bus: BusConfig, common: dict) -> Device:
    return SampledSensor(plant, rng, bus.bitrate, bus.heartbeat_s, node="ANGLE",
                         frame="AngleSamples", sources=[drive_column(k.C_TH, 180.0 / math.pi)],
                         slots=[Slot(f"Angle{i}", f"Sat{i}", 0, i) for i in range(4)],
                         samples_per_frame=4, **common)


def _pressure(plant: Plant, rng: np.random.Generator, bus: BusConfig, common: dict) -> Device:
    names = ("Cap", "Rod", "Supply")
    return SampledSensor(plant, rng, bus.bitrate, bus.heartbeat_s, node="PRESSURE",
                         frame="Pressures",
                         sources=[drive_column(c, 1.0 / BAR) for c in (k.C_PA, k.C_PB, k.C_PR)],
                         slots=[Slot(f"{n}_bar", f"{n}Sat", i, 0) for i, n in enumerate(names)],
                         samples_per_frame=1, **common)


def _tacho(plant: Plant, rng: np.random.Generator, bus: BusConfig, common: dict) -> Device:
    return SampledSensor(plant, rng, bus.bitrate, bus.heartbeat_s, node="TACHO",
                         frame="WheelSpeeds",
                         sources=[pitcher_column(pk.T_W1, RPM), pitcher_column(pk.T_W2, RPM)],
                         slots=[Slot("Upper_rpm", "UpperSat", 0, 0),
                                Slot("Lower_rpm", "LowerSat", 1, 0)],
                         samples_per_frame=1, **common)


def _regulator(plant: Plant, rng: np.random.Generator, bus: BusConfig, common: dict) -> Device:
    atm = plant.machine.drive.ambient_pa
    reg = RegulatorNode(plant, rng, bus.bitrate, bus.heartbeat_s, node="REGULATOR",
                        frame="RegulatorStatus",
                        sources=[drive_column(k.C_PR, 1.0 / BAR, -atm / BAR)],
                        slots=[Slot("Output_bar", "Sat", 0, 0)], samples_per_frame=1,
                        extra=lambda: {"SetpointClamped": int(reg.clamped)}, **common)
    return reg


def _positioner(plant: Plant, rng: np.random.Generator, bus: BusConfig, common: dict) -> Device:
    pos = plant.positioner
    return PositionerNode(plant, rng, bus.bitrate, bus.heartbeat_s, node="POSITIONER",
                          frame="PositionerStatus",
                          sources=[constant(lambda: pos.position_m * 1e3)],
                          slots=[Slot("Position_mm", "Sat", 0, 0)], samples_per_frame=1,
                          extra=lambda: {"InPosition": int(pos.in_position),
                                         "Moving": int(pos.moving)}, **common)


SAMPLED = {"torque_cell": _torque, "potentiometer": _angle, "pressure": _pressure,
           "tachometer": _tacho, "regulator": _regulator, "positioner": _positioner}


def sampled_devices(plant: Plant, cfg: MachineConfig, seed: int) -> list[Device]:
    """Torque cell, potentiometer, pressure transducers, tachometers, regulator, positioner."""
    out: list[Device] = []
    bank = SensorBank()  # their signals are conditioned together, one kernel call a chunk
    for spec in cfg.devices:
        if isinstance(spec, AnalogSpec):
            common = {"spec": spec, "dt_s": plant.dt_ns * 1e-9, "bank": bank}
            out.append(SAMPLED[spec.kind](plant, device_rng(seed, spec.kind), cfg.bus, common))
    return out


def build_devices(plant: Plant, cfg: MachineConfig, seed: int) -> list[Device]:
    """Every configured device, one per CAN node, each with its own seeded generator."""
    bus = cfg.bus
    devs = sampled_devices(plant, cfg, seed)
    switches = [s for s in cfg.devices if isinstance(s, SwitchSpec)]
    if switches:
        devs.append(SwitchTerminal(plant, device_rng(seed, "switches"), bus.bitrate,
                                   bus.heartbeat_s, switches))
    gates = [s for s in cfg.devices if isinstance(s, GateSpec)]
    curtain = next((s for s in cfg.devices if isinstance(s, CurtainSpec)), None)
    if gates or curtain:
        devs.append(GateTerminal(plant, device_rng(seed, "gates"), bus.bitrate, bus.heartbeat_s,
                                 gates, curtain))
    kinds = {"valve": ValveNode, "feed": FeedNode, "safety": SafetyNode}
    for spec in cfg.devices:
        if isinstance(spec, StatusSpec):
            rng = device_rng(seed, spec.kind)
            if spec.kind == "wheels":
                devs.append(WheelNode(plant, rng, bus.bitrate, bus.heartbeat_s))
            else:
                devs.append(kinds[spec.kind](plant, rng, bus.bitrate, bus.heartbeat_s, spec))
    return devs



