"""One ball-on-swinging-bat impact: the FE ball against the bat's modes, and what came out.

Sign conventions (docs/design.md §4): omega > 0 in the swing direction (+z at the impact point),
the pitched ball moves at -v_p, the hit ball at +v_h; r is the impact point's distance
from the pivot. Eq 7 as docs/design.md writes it: e = (v_h - omega2 r) / (v_p + omega1 r);
collision efficiency e_A = (v_h - omega1 r) / (v_p + omega1 r).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from . import ballfe
from .ball import Ball
from .bat import Bat
from .batmodal import BatModal, bat_modal, swing_omega
from .batresponse import bat_response, swing_target
from .blas import single_threaded
from .errors import ModelError
from .grip import Grip
from .pivotfilter import DEFAULT_CUTOFF_HZ, check_cutoff, lowpass_peak

GRIP_END_M = 0.250  # the fixture's two rubber grips hold the bat up to here (from the knob)
# The bat's response (pivot reaction, stress) is followed this long from first contact: the
# flexural wave needs ~0.5-0.8 ms to reach the pivot, so the reaction peaks around the end
# of contact or after it, in the free vibration; 2 ms covers that and the first cycles of
# modes 2-3. The pivot reaction's maximum depends on this window (stated with the result).
RESPONSE_WINDOW_S = 2e-3
RESPONSE_SAMPLE_S = 5e-6


@dataclass(frozen=True)
class BatImpact:
    """Result of one impact; SI units, histories at the solver's force samples."""

    bat: str
    ball: str
    location_m: float
    swing_speed_m_s: float
    pitch_speed_m_s: float
    hit_speed_m_s: float
    omega_before_rad_s: float
    omega_after_rad_s: float
    cor: float
    e_a: float
    peak_force_N: float  # noqa: N815
    contact_time_s: float
    t_s: np.ndarray  # FE samples, then the bat's free response to RESPONSE_WINDOW_S
    force_N: np.ndarray  # noqa: N815
    pivot_reaction_N: np.ndarray  # noqa: N815 - force of the pivot on the bat (+ swing dir.)
    pivot_reaction_max_N: float  # noqa: N815
    x_m: np.ndarray
    peak_stress_Pa: np.ndarray  # noqa: N815 - per beam node, max over time
    peak_bending_stress_Pa: float  # noqa: N815 - outside the grips (x >= GRIP_END_M)
    peak_bending_stress_at_m: float
    hoop_freq_hz: float | None
    energy: dict[str, float]
    steps: int
    n_elements: int
    # The reaction low-passed (pivotfilter: 2nd-order Butterworth, zero phase) at the
    # cut-off, on t_s; None where a result carries no history to filter (a surface's).
    pivot_reaction_filtered_N: np.ndarray | None = None  # noqa: N815
    pivot_reaction_filtered_max_N: float | None = None  # noqa: N815
    reaction_cutoff_hz: float = DEFAULT_CUTOFF_HZ
    # The core's (the wood's, under a sleeve) outer-fibre stress, per node and its peak
    # outside the grips; the same as peak_stress_Pa for a bat without a sleeve.
    peak_core_stress_Pa: np.ndarray | None = None  # noqa: N815
    peak_core_bending_stress_Pa: float | None = None  # noqa: N815
    peak_core_bending_stress_at_m: float | None = None
    grip: Grip | None = None  # None: the rigid pin
    response_energy: dict[str, float] | None = None  # batresponse.response_ledger

    def as_dict(self) -> dict[str, Any]:
        """The CLI's JSON keys (mm, m/s, N, Pa, ms, J)."""
        return {
            "bat": self.bat,
            "ball": self.ball,
            "location_mm": round(self.location_m * 1e3, 6),
            "swing_speed_mps": self.swing_speed_m_s,
            "pitch_speed_mps": self.pitch_speed_m_s,
            "hit_speed_mps": self.hit_speed_m_s,
            "bat_omega_before_rad_s": self.omega_before_rad_s,
            "bat_omega_after_rad_s": self.omega_after_rad_s,
            "cor": self.cor,
            "e_a": self.e_a,
            "peak_force_N": self.peak_force_N,
            "contact_time_ms": self.contact_time_s * 1e3,
            "pivot_reaction_max_N": self.pivot_reaction_max_N,
            "peak_bending_stress_Pa": self.peak_bending_stress_Pa,
            "peak_bending_stress_at_mm": self.peak_bending_stress_at_m * 1e3,
            "hoop_freq_hz": self.hoop_freq_hz,
            "energy": self.energy,
            "pivot_reaction_filtered_max_N": self.pivot_reaction_filtered_max_N,
            "reaction_cutoff_hz": self.reaction_cutoff_hz,
            "peak_core_bending_stress_Pa": self.peak_core_bending_stress_Pa,
            "peak_core_bending_stress_at_mm": (None if self.peak_core_bending_stress_at_m is None
                                               else self.peak_core_bending_stress_at_m * 1e3),
            "grip_stiffness_N_m": None if self.grip is None else self.grip.stiffness_N_m,
            "grip_damping_N_s_m": None if self.grip is None else self.grip.damping_N_s_m,
            "response_energy": self.response_energy,
        }


def check_impact_inputs(bat: Bat, location_m: float, swing_speed_m_s: float,
                        pitch_speed_m_s: float) -> None:
    """One clear line for an impact that cannot happen on this machine."""
    for name, value in (("swing speed", swing_speed_m_s), ("pitch speed", pitch_speed_m_s)):
        if not isinstance(value, int | float) or not math.isfinite(value) or value < 0:
            raise ModelError(f"{name} {value!r} m/s is not allowed: use a finite speed >= 0")
    if swing_speed_m_s == 0 and pitch_speed_m_s == 0:
        raise ModelError("swing speed and pitch speed are both 0: nothing would collide")
    lo, hi = GRIP_END_M, bat.length_m
    if not isinstance(location_m, int | float) or not math.isfinite(location_m) or not (
        lo <= location_m < hi
    ):
        shown = location_m * 1e3 if isinstance(location_m, int | float) else location_m
        raise ModelError(
            f"impact location {shown!r} mm is off the hitting surface of '{bat.name}': "
            f"use {lo * 1e3:.0f} to {hi * 1e3:.0f} mm from the knob (the grips end at "
            f"{lo * 1e3:.0f} mm, the barrel at {hi * 1e3:.0f} mm)"
        )


# The last model used, with what it was asked for: a session's shots at one location find
# it by identity, without hashing the whole frozen Bat for bat_modal's cache (~10 us).
_last: list = [None]


def _modal(bat: Bat, location_m: float, n_modes: int, grip: Grip | None) -> BatModal:
    """bat_modal(bat, location_m, n_modes=n_modes, grip=grip), the last one kept at hand."""
    last = _last[0]
    if (last is not None and last[0] is bat and last[1] == location_m and last[2] == n_modes
            and last[3] is grip):
        return last[4]
    modal = bat_modal(bat, location_m, n_modes=n_modes, grip=grip)
    _last[0] = (bat, float(location_m), int(n_modes), grip, modal)
    return modal


def _free_nodes(modal: BatModal) -> np.ndarray:
    """The beam's nodes outside the grips (x >= GRIP_END_M), found once per model."""
    free = modal.derived.get("free_nodes")
    if free is None:
        free = modal.derived.setdefault("free_nodes", np.flatnonzero(modal.beam.x >= GRIP_END_M))
    return free


@single_threaded
def bat_impact(
    bat: Bat,
    ball: Ball,
    location_m: float,
    swing_speed_m_s: float,
    pitch_speed_m_s: float,
    mesh: str = "default",
    n_modes: int = 60,
    options: ballfe.FEOptions | None = None,
    grip: Grip | None = None,
    reaction_cutoff_hz: float = DEFAULT_CUTOFF_HZ,
) -> BatImpact:
    """Normal impact of a pitched ball on the swinging bat at location_m (m from the knob).

    grip: the pivot's spring-damper (solver/grip.py), None for the rigid pin;
    reaction_cutoff_hz: the filtered pivot reaction's cut-off (Hz).
    """
    check_impact_inputs(bat, location_m, swing_speed_m_s, pitch_speed_m_s)
    check_cutoff(reaction_cutoff_hz, RESPONSE_SAMPLE_S)
    modal = _modal(bat, location_m, n_modes, grip)
    free = _free_nodes(modal)  # found before the FE run: afterwards the caches are cold
    omega1 = swing_omega(bat, swing_speed_m_s)
    run = ballfe.impact(ball, pitch_speed_m_s, swing_target(modal, omega1), mesh=mesh,
                        options=options)
    n = len(run.t_s)
    first = int(np.argmax(run.force_N > 0))  # 0 if the ball never pushed
    t_first = float(run.t_s[first]) if run.force_N[first] > 0 else 0.0
    tail = np.arange(run.t_s[-1] + RESPONSE_SAMPLE_S, t_first + RESPONSE_WINDOW_S,
                     RESPONSE_SAMPLE_S)
    t_all = np.concatenate([run.t_s, tail])
    f_all = np.zeros(len(t_all))
    f_all[:n] = run.force_N
    resp = bat_response(modal, omega1, t_all, f_all)
    omega2 = modal.omega_of(run.qd_final)
    r = location_m - bat.pivot_m
    v_h = run.final_velocity_m_s
    approach = pitch_speed_m_s + omega1 * r
    # Inside the grips the fixture, not the bat, takes the load (and the rigid pin of the
    # model overstates the knob's whip there): report the peak where the bat is free.
    i_peak = int(free[np.argmax(resp.peak_stress_Pa[free])])
    i_core = (i_peak if resp.peak_core_stress_Pa is resp.peak_stress_Pa
              else int(free[np.argmax(resp.peak_core_stress_Pa[free])]))
    grid, filtered, filtered_max = lowpass_peak(t_all, resp.pivot_reaction_N,
                                                reaction_cutoff_hz, RESPONSE_SAMPLE_S)
    ledger = run.ledger.as_dict()
    energy = {
        "kinetic_in_J": ledger["kinetic_in"],
        "ball_translation_J": ledger["ball_translation"],
        "ball_internal_J": ledger["ball_internal"],
        "bat_rigid_J": ledger["target_rigid"],
        "bat_vibration_J": ledger["target_vibration"],
        "dissipated_viscoelastic_J": ledger["viscoelastic"],
        "dissipated_bulk_viscosity_J": ledger["bulk_viscosity"],
        "hourglass_J": ledger["hourglass"],
        "contact_J": ledger["contact"],
        "dissipated_structural_J": ledger["structural"],
        "residual_J": ledger["residual"],
    }
    return BatImpact(
        bat=bat.name,
        ball=ball.name,
        location_m=location_m,
        swing_speed_m_s=swing_speed_m_s,
        pitch_speed_m_s=pitch_speed_m_s,
        hit_speed_m_s=v_h,
        omega_before_rad_s=omega1,
        omega_after_rad_s=omega2,
        cor=(v_h - omega2 * r) / approach,
        e_a=(v_h - omega1 * r) / approach,
        peak_force_N=run.peak_force_N,
        contact_time_s=run.contact_time_s,
        t_s=t_all,
        force_N=f_all,
        pivot_reaction_N=resp.pivot_reaction_N,
        pivot_reaction_max_N=resp.pivot_reaction_max_N,
        x_m=resp.x_m,
        peak_stress_Pa=resp.peak_stress_Pa,
        peak_bending_stress_Pa=float(resp.peak_stress_Pa[i_peak]),
        peak_bending_stress_at_m=float(resp.x_m[i_peak]),
        hoop_freq_hz=modal.hoop_freq_hz,
        energy=energy,
        steps=run.steps,
        n_elements=run.n_elements,
        pivot_reaction_filtered_N=np.interp(t_all, grid, filtered),
        pivot_reaction_filtered_max_N=filtered_max,
        reaction_cutoff_hz=float(reaction_cutoff_hz),
        peak_core_stress_Pa=resp.peak_core_stress_Pa,
        peak_core_bending_stress_Pa=float(resp.peak_core_stress_Pa[i_core]),
        peak_core_bending_stress_at_m=float(resp.x_m[i_core]),
        grip=grip,
        response_energy=resp.energy,
    )
