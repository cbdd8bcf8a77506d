"""Fit G0 and beta of Eq 1 to a measured load-time curve on the rigid load cell (Fig 2), or
to a target COR and dynamic stiffness on the rigid wall (today's ball specifications).

As in the paper, Ginf (from quasi-static tests) and K are held and only G0 and beta are fitted,
by matching the FE force history of the ball at the test speed to the measured one.

Measured curve: a CSV file with columns time_s (seconds) and force_N (newtons), comma
separated, optionally led by a header row naming those two columns (in either order);
blank lines and lines starting with '#' are skipped. The measured clock may start anywhere:
the FE curve is shifted in time by a third fitted parameter, started by matching the first
crossing of half the peak force. Least squares (scipy.optimize.least_squares) runs on
(ln G0, ln beta, shift), with Ginf < G0 kept by a bound.

Targets: the ball fired at a speed onto the rigid flat wall gives a COR and a peak force F;
its dynamic stiffness is DS = F^2 / (m v^2), the stiffness of the linear spring that would
give the same peak force (a mass m on a spring k hitting at v peaks at v sqrt(k m)); ASTM
F2845 normalises its measured peak force so (docs/models.md). G0 and beta are solved for
both targets by least squares on (ln G0, ln beta), Ginf and K held.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .ball import Ball
from .ballfe import FEOptions, impact
from .blas import single_threaded
from .errors import ModelError, SolverError
from .fields import read_input
from .target import rigid_wall
from .wall import wall_impact

COLUMNS = ("time_s", "force_N")
CURVE_MAX_BYTES = 64 << 20  # a load-cell curve of a million rows is ~30 MB of CSV
# Finite-difference steps of the Jacobian: 1 % in G0 and beta, 2 us in the shift, big enough
# to step over the contact-discretisation ripple of the FE force, small for the fit.
STEPS = np.array([0.01, 0.01, 2e-6])
N_PER_M_PER_LBF_PER_IN = 4.4482216152605 / 0.0254  # ASTM F2845 states DS in lbf/in
# The targets' fit: 2 % steps in ln G0 and ln beta for the Jacobian (a step moves COR by
# ~1 % and the peak force by ~0.3 % near a baseball's constants, traditional ball at
# 26.8 m/s), and the accuracy a result must reach, relative: 0.1 % in COR (0.0005 at 0.55,
# below the third decimal that ball specifications state), 0.5 % in DS (the peak force to
# 0.25 %).
TARGET_STEP = 0.02
COR_TOLERANCE = 1e-3
DS_TOLERANCE = 5e-3


@dataclass(frozen=True)
class FitResult:
    """Fitted constants and how well the FE curve then matches the measured one."""

    G0_Pa: float  # noqa: N815
    beta_per_s: float
    rms_error_N: float  # noqa: N815 - rms of FE minus measured force over the samples
    time_shift_s: float  # FE time + shift = measured time
    evaluations: int  # FE runs made
    ball: Ball  # the input ball with the fitted G0 and beta


def read_load_curve(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """(time s, force N) arrays from a CSV file as described in the module docstring."""
    where = str(path)
    try:
        text = read_input(path, CURVE_MAX_BYTES).decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ModelError(f"{where}: the load curve is not UTF-8 text (byte {exc.start})") from exc
    rows: list[tuple[int, list[str]]] = []
    for number, line in enumerate(text.splitlines(), start=1):
        stripped = line.strip()
        if stripped and not stripped.startswith("#"):
            rows.append((number, [cell.strip() for cell in stripped.split(",")]))
    order = (0, 1)
    if rows and not _numeric(rows[0][1]):
        number, header = rows.pop(0)
        if sorted(header) != sorted(COLUMNS):
            raise ModelError(f"{where}: line {number}: header {header} must name columns {COLUMNS}")
        order = (header.index("time_s"), header.index("force_N"))
    data = []
    for number, cells in rows:
        if len(cells) != 2 or not _numeric(cells):
            raise ModelError(f"{where}: line {number}: expected two numbers, got {','.join(cells)}")
        data.append((float(cells[order[0]]), float(cells[order[1]])))
    if len(data) < 5:
        raise ModelError(f"{where}: {len(data)} data rows; a load curve needs at least 5")
    arr = np.array(data)
    time, force = arr[:, 0], arr[:, 1]
    if not np.all(np.isfinite(arr)):
        raise ModelError(f"{where}: the load curve has non-finite values")
    if np.any(np.diff(time) <= 0.0):
        raise ModelError(f"{where}: time_s must increase strictly from row to row")
    if force.max() <= 0.0:
        raise ModelError(f"{where}: force_N never rises above 0: not a load curve")
    return time, force


def _numeric(cells: list[str]) -> bool:
    """Whether every cell parses as a float."""
    try:
        [float(c) for c in cells]
    except ValueError:
        return False
    return True


def _half_rise(t: np.ndarray, f: np.ndarray) -> float:
    """Time of the first crossing of half the peak (s), interpolated."""
    i = int(np.flatnonzero(f >= 0.5 * f.max())[0])
    if i == 0:
        return float(t[0])
    return float(np.interp(0.5 * f.max(), [f[i - 1], f[i]], [t[i - 1], t[i]]))


@single_threaded
def fit_ball(
    path: str | Path,
    ball: Ball,
    speed_m_s: float,
    initial: tuple[float, float] | None = None,
    mesh: str = "default",
    options: FEOptions | None = None,
) -> FitResult:
    """Fit (G0 Pa, beta 1/s) of `ball` to the load curve in `path` at speed_m_s (m/s).

    initial: starting (G0, beta); the ball's own values when None.
    """
    t_meas, f_meas = read_load_curve(path)
    g0, beta = initial if initial is not None else (ball.G0_Pa, ball.beta_per_s)
    if not (g0 > ball.Ginf_Pa and beta > 0.0):
        raise ModelError(f"initial G0 = {g0:g} Pa must exceed Ginf = {ball.Ginf_Pa:g} Pa, beta > 0")
    evaluations = 0

    def curve(x: np.ndarray) -> np.ndarray:
        nonlocal evaluations
        evaluations += 1
        trial = dataclasses.replace(ball, G0_Pa=math.exp(x[0]), beta_per_s=math.exp(x[1]))
        try:
            run = impact(trial, speed_m_s, rigid_wall(), mesh=mesh, options=options)
        except SolverError:
            # A trial ball too soft for the mesh: a curve of zeros is a poor, finite answer.
            return -f_meas
        return np.interp(t_meas - x[2], run.t_s, run.force_N, left=0.0, right=0.0) - f_meas

    def jacobian(x: np.ndarray) -> np.ndarray:
        base = curve(x)
        cols = []
        for k in range(3):
            dx = np.zeros(3)
            dx[k] = STEPS[k]
            cols.append((curve(x + dx) - base) / STEPS[k])
        return np.column_stack(cols)

    first = impact(
        dataclasses.replace(ball, G0_Pa=g0, beta_per_s=beta),
        speed_m_s,
        rigid_wall(),
        mesh=mesh,
        options=options,
    )
    shift0 = _half_rise(t_meas, f_meas) - _half_rise(first.t_s, first.force_N)
    x0 = np.array([math.log(g0), math.log(beta), shift0])
    lower = [math.log(ball.Ginf_Pa * 1.001), math.log(1.0), -np.inf]
    from scipy.optimize import least_squares  # here: its import costs ~0.3 s `impact` never needs

    solution = least_squares(
        curve,
        x0,
        jac=jacobian,
        bounds=(lower, [np.inf, math.log(1e7), np.inf]),
        x_scale=np.array([1.0, 1.0, 1e-5]),
        xtol=1e-4,
        ftol=1e-6,
        max_nfev=40,
    )
    g0_fit, beta_fit = math.exp(solution.x[0]), math.exp(solution.x[1])
    return FitResult(
        G0_Pa=g0_fit,
        beta_per_s=beta_fit,
        rms_error_N=float(np.sqrt(np.mean(solution.fun**2))),
        time_shift_s=float(solution.x[2]),
        evaluations=evaluations + 1,
        ball=dataclasses.replace(ball, G0_Pa=g0_fit, beta_per_s=beta_fit),
    )


@dataclass(frozen=True)
class TargetFit:
    """G0 and beta fitted to a COR and a dynamic stiffness, and what the fitted ball gives."""

    G0_Pa: float  # noqa: N815
    beta_per_s: float
    cor: float  # the fitted ball's COR on the rigid wall at the fit speed
    dynamic_stiffness_N_m: float  # noqa: N815 - the fitted ball's F^2 / (m v^2)
    peak_force_N: float  # noqa: N815
    evaluations: int  # FE runs made
    ball: Ball  # the input ball with the fitted G0 and beta


def dynamic_stiffness(peak_force_N: float, mass_kg: float, speed_m_s: float) -> float:  # noqa: N803
    """Dynamic stiffness (N/m) from a peak force (N), the ball's mass (kg) and speed (m/s)."""
    return peak_force_N**2 / (mass_kg * speed_m_s**2)


def _check_targets(speed_m_s: float, cor: float, stiffness_N_m: float) -> None:  # noqa: N803
    """One clear line for a target that no ball can have."""
    for name, value, ok, allowed in (
        ("speed", speed_m_s, speed_m_s > 0, "a speed > 0 m/s"),
        ("COR", cor, 0.0 < cor < 1.0, "a COR between 0 and 1"),
        ("dynamic stiffness", stiffness_N_m, stiffness_N_m > 0, "a stiffness > 0"),
    ):
        if not (math.isfinite(value) and ok):
            raise ModelError(f"{name} {value!r} is not allowed: use {allowed}")


@single_threaded
def fit_ball_to_targets(
    ball: Ball,
    speed_m_s: float,
    cor: float,
    stiffness_N_m: float,  # noqa: N803
    initial: tuple[float, float] | None = None,
    mesh: str = "default",
    options: FEOptions | None = None,
) -> TargetFit:
    """(G0 Pa, beta 1/s) of `ball` that give COR `cor` and dynamic stiffness stiffness_N_m
    (N/m) on the rigid wall at speed_m_s (m/s); Ginf, K, mass and size held.

    initial: starting (G0, beta); the ball's own values when None. A target the held
    constants cannot reach (say, a stiffness below what Ginf alone gives) is a ModelError
    naming the closest values reached.
    """
    _check_targets(speed_m_s, cor, stiffness_N_m)
    g0, beta = initial if initial is not None else (ball.G0_Pa, ball.beta_per_s)
    if not (g0 > ball.Ginf_Pa and beta > 0.0):
        raise ModelError(f"initial G0 = {g0:g} Pa must exceed Ginf = {ball.Ginf_Pa:g} Pa, beta > 0")
    runs: dict[tuple[float, float], tuple[float, float]] = {}

    def figures(x: np.ndarray) -> tuple[float, float]:
        key = (float(x[0]), float(x[1]))
        if key not in runs:
            trial = dataclasses.replace(ball, G0_Pa=g0 * math.exp(x[0]),
                                        beta_per_s=beta * math.exp(x[1]))
            try:
                run = wall_impact(trial, speed_m_s, mesh=mesh, options=options)
                runs[key] = (run.cor, run.peak_force_N)
            except SolverError:
                # A trial ball too soft for the mesh: far from any target, finitely.
                runs[key] = (0.0, 0.0)
        return runs[key]

    def residual(x: np.ndarray) -> np.ndarray:
        e, peak = figures(x)
        k = dynamic_stiffness(peak, ball.mass_kg, speed_m_s)
        return np.array([e / cor - 1.0, k / stiffness_N_m - 1.0])

    # Offsets of ln G0 and ln beta from the start, so that diff_step is a relative step.
    lower = [math.log(ball.Ginf_Pa * 1.001 / g0), math.log(1.0 / beta)]
    from scipy.optimize import least_squares

    solution = least_squares(residual, np.zeros(2), diff_step=TARGET_STEP,
                             bounds=(lower, [np.inf, math.log(1e7 / beta)]),
                             xtol=1e-4, ftol=1e-8, max_nfev=40)
    e, peak = figures(solution.x)
    k = dynamic_stiffness(peak, ball.mass_kg, speed_m_s)
    if abs(e / cor - 1.0) > COR_TOLERANCE or abs(k / stiffness_N_m - 1.0) > DS_TOLERANCE:
        raise ModelError(
            f"COR {cor:g} and dynamic stiffness {stiffness_N_m / 1e3:g} kN/m at {speed_m_s:g} m/s "
            f"cannot both be met with Ginf = {ball.Ginf_Pa / 1e6:g} MPa and K = "
            f"{ball.K_Pa / 1e6:g} MPa held: the closest is COR {e:.4f}, {k / 1e3:.0f} kN/m"
        )
    g0_fit, beta_fit = g0 * math.exp(solution.x[0]), beta * math.exp(solution.x[1])
    return TargetFit(
        G0_Pa=g0_fit,
        beta_per_s=beta_fit,
        cor=e,
        dynamic_stiffness_N_m=k,
        peak_force_N=peak,
        evaluations=len(runs),
        ball=dataclasses.replace(ball, G0_Pa=g0_fit, beta_per_s=beta_fit),
    )
