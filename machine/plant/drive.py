"""The pneumatic drive as a plant: fixed sub-steps on an integer-ns clock, valve events, faults.

Commands take effect on the sub-step grid (default 20 us). The valve's spool starts to
move `response_s` after its act time and crosses centre-to-end in `travel_s`. The hook
for the impact is `apply_torque`: a torque history on the bat shaft (what the FE solver's
reaction will be), summed into the bat's equation of motion.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from solver.errors import ModelError

from ..config.drive import BAR, DriveConfig
from . import drive_kernel as k
from .substeps import step_offsets

SPOOL = {"extend": 1.0, "centre": 0.0, "retract": -1.0}


@functools.cache
def zero_torque(n: int) -> np.ndarray:
    """n zeros, shared: the external torque when there is none. Never written (the kernels
    only read it); not flagged read-only, which would make numba compile them a second time."""
    return np.zeros(n)


@dataclass(frozen=True)
class Fault:
    """Something the plant reports: kind ('overtravel', 'home_impact'), time (ns), speed (m/s)."""

    kind: str
    t_ns: int
    speed_mps: float


@dataclass(frozen=True)
class Ledger:
    """Energy account since the start (J): work in, kinetic and elastic energy, losses."""

    air_work: float  # by the air on piston and rod (net of the atmosphere on the rod)
    friction: float  # seal friction
    stops: float  # into the hard stops and their bumpers (stored + dissipated)
    cell_damping: float  # torque cell's internal damping
    external_work: float  # by the external (impact) torque on the bat
    kinetic: float  # piston, rack, pinion, fixture and bat
    cell_elastic: float
    air_mass_kg: float  # taken from the supply: the line's flow plus the reservoir's loss

    @property
    def residual(self) -> float:
        """Work in minus energy out (J); zero for an exact integration."""
        out = self.kinetic + self.cell_elastic + self.friction + self.stops + self.cell_damping
        return self.air_work + self.external_work - out


@dataclass(frozen=True)
class DriveChunk:
    """Trace of one advance: end times (ns) of each sub-step and one row per sub-step."""

    t_ns: np.ndarray  # (n,) int64
    rows: np.ndarray  # (n, drive_kernel.N_TRACE)

    def col(self, c: int) -> np.ndarray:
        """One column of the trace (see drive_kernel.C_*)."""
        return self.rows[:, c]


def kernel_params(cfg: DriveConfig, bat_inertia_kgm2: float) -> np.ndarray:
    """The kernel's parameter vector for a drive carrying a bat of the given MOI (kg m^2)."""
    c, v, s, f = cfg.cylinder, cfg.valve, cfg.supply, cfg.friction
    p = np.zeros(k.N_PARAM)
    p[k.P_ACAP], p[k.P_AANN], p[k.P_AROD] = c.area_cap_m2, c.area_annulus_m2, c.area_rod_m2
    p[k.P_STROKE], p[k.P_V0A], p[k.P_V0B] = c.stroke_m, c.dead_cap_m3, c.dead_rod_m3
    p[k.P_MUP], p[k.P_RPIN] = cfg.upstream_mass_kg, cfg.pinion_radius_m
    p[k.P_IDN] = bat_inertia_kgm2 + cfg.fixture_inertia_kgm2
    p[k.P_KT] = cfg.cell_stiffness_nm_rad
    i_up = cfg.upstream_mass_kg * cfg.pinion_radius_m**2
    i_red = 1.0 / (1.0 / i_up + 1.0 / p[k.P_IDN])
    p[k.P_CT] = 2.0 * cfg.cell_damping_ratio * math.sqrt(cfg.cell_stiffness_nm_rad * i_red)
    p[k.P_CS], p[k.P_BS], p[k.P_CE], p[k.P_BE] = v.c_supply, v.b_supply, v.c_exhaust, v.b_exhaust
    p[k.P_BLAM], p[k.P_OVERLAP] = v.laminar_ratio, v.overlap
    p[k.P_CENTRE_EXH] = 1.0 if v.centre_exhaust else 0.0
    p[k.P_PATM], p[k.P_TAMB], p[k.P_HA] = cfg.ambient_pa, cfg.temperature_k, cfg.heat_transfer_w_k
    p[k.P_VR], p[k.P_PLINE] = s.reservoir_m3, cfg.ambient_pa + s.line_pa_g
    p[k.P_CREG], p[k.P_BREG], p[k.P_BAND] = s.c_regulator, s.b_regulator, s.band_pa
    p[k.P_FC0], p[k.P_FCP], p[k.P_FS_RATIO] = f.coulomb_n, f.coulomb_per_bar_n, f.static_ratio
    p[k.P_VS], p[k.P_SIGMA], p[k.P_VEPS] = f.stribeck_m_s, f.viscous_n_s_m, f.smoothing_m_s
    p[k.P_LCUSH_A] = p[k.P_LCUSH_B] = cfg.cushion_length_m
    p[k.P_CCUSH] = cfg.cushion_c
    p[k.P_KSTOP], p[k.P_CSTOP] = cfg.stop_stiffness_n_m, cfg.stop_damping_n_s_m
    return p


class Drive:
    """Cylinder, valve, regulator, rack, torque cell, fixture and bat, stepped in integer ns."""

    def __init__(
        self,
        cfg: DriveConfig,
        bat_inertia_kgm2: float,
        swing_radius_m: float,
        pressure_pa_g: float,
        dt_ns: int = 20_000,
        hold: str = "retract",
    ) -> None:
        self.cfg = cfg
        self.bat_inertia_kgm2 = bat_inertia_kgm2
        self.swing_radius_m = swing_radius_m
        self.dt_ns = dt_ns
        self.p = kernel_params(cfg, bat_inertia_kgm2)
        self.t_ns = 0
        self.faults: list[Fault] = []
        self._events: list[tuple[int, float]] = []  # (grid time ns, spool target)
        self._torque: list[tuple[int, int, np.ndarray]] = []  # (t0 ns, dt ns, samples N m)
        self._contact = {"far": False, "home": False}
        self._onto = np.empty(0, dtype=np.int64)  # _check_stops' scratch
        self._dt_s = dt_ns * 1e-9  # the sub-step (s) and the spool's rate (1/s), for the kernel
        self._rate = 1.0 / cfg.valve.travel_s
        self.p_set = cfg.ambient_pa + self._checked(pressure_pa_g)
        self.spool = self.target = SPOOL[hold]
        self.y = self._rest_state(hold)
        self._reservoir0_kg = self._reservoir_kg()

    # -- commands -------------------------------------------------------------------------
    def _checked(self, pressure_pa_g: float) -> float:
        top = self.cfg.supply.max_pa_g
        if not (math.isfinite(pressure_pa_g) and 0.0 <= pressure_pa_g <= top):
            raise ModelError(
                f"pressure {pressure_pa_g / BAR:g} bar is outside the regulator's range "
                f"0..{top / BAR:g} bar (gauge)"
            )
        return pressure_pa_g

    def set_pressure(self, pressure_pa_g: float) -> None:
        """Regulator setpoint (Pa gauge); refused outside 0..the regulator's maximum."""
        self.p_set = self.cfg.ambient_pa + self._checked(pressure_pa_g)

    def command_valve(self, position: str, at_ns: int) -> int:
        """Schedule the spool to move to 'extend', 'centre' or 'retract' from at_ns; returns
        the grid time (ns) at which the spool starts to move."""
        start = self._grid(max(at_ns, self.t_ns) + round(self.cfg.valve.response_s * 1e9))
        self._events.append((start, SPOOL[position]))
        self._events.sort(key=lambda e: e[0])
        return start

    def cancel_valve_events(self) -> None:
        """Drop spool moves not yet started."""
        self._events.clear()

    def apply_torque(self, t0_ns: int, dt_ns: int, torque_nm: np.ndarray) -> None:
        """Add an external torque history on the bat shaft (N m, + along the swing)."""
        self._torque.append((t0_ns, dt_ns, np.asarray(torque_nm, dtype=float)))

    # -- stepping -------------------------------------------------------------------------
    def advance_to(self, t_ns: int) -> DriveChunk:
        """Integrate up to the last grid time <= t_ns and return the trace of the sub-steps."""
        n = max(0, (t_ns - self.t_ns) // self.dt_ns)
        rows = np.empty((n, k.N_TRACE))
        times = self.t_ns + step_offsets(n, self.dt_ns)
        t_ext = self._external(times)
        dt, rate = self._dt_s, self._rate
        i = 0
        if n and not self._events:  # no spool move due: the whole chunk in one call
            self.spool = k.advance(self.y, self.p, dt, self.spool, self.target, rate, t_ext,
                                   self.p_set, rows)
            self.t_ns += n * self.dt_ns
            i = n
        while True:
            while self._events and self._events[0][0] <= self.t_ns:
                self.target = self._events.pop(0)[1]
            if i >= n:
                break
            seg_end = n
            if self._events:
                seg_end = min(n, i + max(1, (self._events[0][0] - self.t_ns) // self.dt_ns))
            self.spool = k.advance(self.y, self.p, dt, self.spool, self.target, rate,
                                   t_ext[i:seg_end], self.p_set, rows[i:seg_end])
            self.t_ns += (seg_end - i) * self.dt_ns
            i = seg_end
        chunk = DriveChunk(times, rows)
        self._check_stops(chunk)
        return chunk

    def _external(self, times: np.ndarray) -> np.ndarray:
        if not self._torque or times.size == 0:
            return zero_torque(times.shape[0])
        out = np.zeros(times.shape[0])
        mid = times - self.dt_ns // 2  # the torque acting over each sub-step
        keep = []
        for t0, dt, samples in self._torque:
            idx = (mid - t0) // dt
            ok = (idx >= 0) & (idx < samples.shape[0])
            out[ok] += samples[idx[ok]]
            if t0 + dt * samples.shape[0] > times[-1]:
                keep.append((t0, dt, samples))
        self._torque = keep
        return out

    @property
    def quiet(self) -> bool:
        """True when no spool move is scheduled and no external torque is pending: an
        advance is then one kernel call with no torque (what plant_kernel runs)."""
        return not self._events and not self._torque

    def stop_scratch(self, n: int) -> np.ndarray:
        """The stop check's scratch for n sub-steps (written by the kernel)."""
        if self._onto.shape[0] < 2 * n:
            self._onto = np.empty(2 * n, dtype=np.int64)
        return self._onto

    def _check_stops(self, chunk: DriveChunk) -> None:
        n = chunk.rows.shape[0]
        if n == 0:
            return
        onto = self.stop_scratch(n)
        n_far, n_home, far, home = k.stop_arrivals(chunk.rows, self.cfg.cylinder.stroke_m,
                                                   self._contact["far"], self._contact["home"],
                                                   onto)
        self._contact["far"], self._contact["home"] = far, home
        if n_far + n_home:
            self.stop_faults(chunk, onto, n_far, n_home)

    def stop_faults(self, chunk: DriveChunk, onto: np.ndarray, n_far: int, n_home: int) -> None:
        """Record an overtravel or home impact for each stop arrival (drive_kernel.
        stop_arrivals' indices in onto) faster than the configured limit."""
        v = chunk.col(k.C_V)
        for j, i in enumerate(onto[:n_far + n_home].tolist()):
            speed = abs(v[i - 1] if i > 0 else v[i]) / self.cfg.pinion_radius_m
            speed *= self.swing_radius_m
            if speed > self.cfg.overtravel_mps:
                kind = "overtravel" if j < n_far else "home_impact"
                self.faults.append(Fault(kind, int(chunk.t_ns[i]), speed))

    def _grid(self, t_ns: int) -> int:
        return -(-t_ns // self.dt_ns) * self.dt_ns

    def _rest_state(self, hold: str) -> np.ndarray:
        """At rest at home, held by the valve position `hold`, the reservoir at the setpoint."""
        y = np.zeros(k.N_STATE)
        patm, tamb = self.cfg.ambient_pa, self.cfg.temperature_k
        y[k.Y_PR] = self.p_set
        y[k.Y_PA] = self.p_set if hold == "extend" else patm
        y[k.Y_PB] = self.p_set if hold == "retract" else patm
        f_air = k.air_force(self.p, y)
        y[k.Y_X] = min(0.0, f_air / self.cfg.stop_stiffness_n_m)  # squeezed into the home stop
        y[k.Y_TH] = y[k.Y_X] / self.cfg.pinion_radius_m
        va, vb = k.volumes(self.p, y[k.Y_X])
        y[k.Y_MA] = y[k.Y_PA] * va / (k.R_AIR * tamb)
        y[k.Y_MB] = y[k.Y_PB] * vb / (k.R_AIR * tamb)
        return y

    def place(self, angle_rad: float) -> None:
        """Set the bat at rest at an angle by hand (drive vented, valve centred).

        The stationary-bat test of ASTM F2219 mounts the bat at the impact position, free to
        turn; a technician turns it there with the valve centred (both chambers vented).
        """
        if not 0.0 <= angle_rad < self.cfg.stop_rad:
            raise ModelError(f"bat angle {math.degrees(angle_rad):.1f} deg is outside 0.."
                             f"{math.degrees(self.cfg.stop_rad):.1f} deg")
        self.cancel_valve_events()
        self.spool = self.target = SPOOL["centre"]
        y = self.y.copy()
        patm, tamb = self.cfg.ambient_pa, self.cfg.temperature_k
        y[k.Y_TH] = angle_rad
        y[k.Y_X] = angle_rad * self.cfg.pinion_radius_m
        y[k.Y_W] = y[k.Y_V] = 0.0
        y[k.Y_PA] = y[k.Y_PB] = patm
        va, vb = k.volumes(self.p, y[k.Y_X])
        y[k.Y_MA] = patm * va / (k.R_AIR * tamb)
        y[k.Y_MB] = patm * vb / (k.R_AIR * tamb)
        self.y = y

    # -- observation ----------------------------------------------------------------------
    @property
    def angle_rad(self) -> float:
        """Bat angle from home (rad)."""
        return float(self.y[k.Y_TH])

    @property
    def omega_rad_s(self) -> float:
        """Bat angular velocity (rad/s)."""
        return float(self.y[k.Y_W])

    @property
    def swing_speed_mps(self) -> float:
        """Bat speed at the swing point, 150 mm from the barrel end (m/s)."""
        return self.omega_rad_s * self.swing_radius_m

    def _reservoir_kg(self) -> float:
        return float(self.y[k.Y_PR] * self.p[k.P_VR] / (k.R_AIR * self.cfg.temperature_k))

    def ledger(self) -> Ledger:
        """The energy account so far."""
        y, p = self.y, self.p
        twist = y[k.Y_X] / p[k.P_RPIN] - y[k.Y_TH]
        return Ledger(
            air_work=float(y[k.Y_W_AIR]),
            friction=float(y[k.Y_W_FRIC]),
            stops=float(y[k.Y_W_STOP]),
            cell_damping=float(y[k.Y_W_CELL]),
            external_work=float(y[k.Y_W_EXT]),
            kinetic=float(0.5 * p[k.P_MUP] * y[k.Y_V] ** 2 + 0.5 * p[k.P_IDN] * y[k.Y_W] ** 2),
            cell_elastic=float(0.5 * p[k.P_KT] * twist**2),
            air_mass_kg=float(y[k.Y_M_LINE]) + self._reservoir0_kg - self._reservoir_kg(),
        )
