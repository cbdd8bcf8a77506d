"""FE impact of the viscoelastic ball on a flat, linear (modal) target.

The ball is an axisymmetric mesh (ballmesh.py) about z, the impact direction; the target is a
plane z = w(t) perpendicular to z (a bat is treated as locally flat there), moving with its
modes (target.py). The ball starts just clear of the plane, moving at -speed along z; its
nodes are held in contact by node-on-plane penalty springs. The whole time loop is one numba
call (ballfe_kernels.run_impact); this module prepares its arrays and reads its results.

Contact time is first-to-last step with a nonzero contact force (as Hertz's); the pulse width
is the time above 1 % of the peak force, which ignores brief grazing re-contacts. The run
ends when, with no
contact for `quiet_steps` steps, the ball's centre has receded `recede_fraction` R from its
distance at the last contact and is moving away from the surface; the COM velocity is then
exactly final, as nothing else acts on the ball. Histories are sampled every `stride` steps,
the stride doubling whenever `n_samples` would be exceeded (every step for short runs).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from . import ballfe_element as el
from . import ballfe_kernels as kn
from . import ballfe_setup as setup
from .ball import Ball
from .ballmesh import BallMesh, ball_mesh
from .errors import ModelError, SolverError
from .target import ModalTarget

# The speeds this model is for: below 0.1 m/s a contact is a quasi-static press (gravity,
# which the model leaves out, matters) lasting seconds of simulated time; above 300 m/s,
# three times any bat-ball closing speed, the viscoelastic law is far outside its data.
MIN_CLOSING_M_S = 0.1
MAX_CLOSING_M_S = 300.0
# A contact lasts about a millisecond; 50 ms of simulated time (tens of thousands of steps
# of the default mesh) bounds every run, whatever its inputs.
MAX_TIME_S = 0.05
# The step is tssfac times the smallest element estimate L / c. At rest that estimate is
# 1.52 (fine mesh) to 1.69 (coarse) times below the assembled mesh's true critical step
# 2 / omega_max (tools/ball_stable_step.py), but not in a hard impact: the compressed
# mesh's tangent stiffens faster than the estimate shrinks, and the ratio falls: on the
# wall at 30-74 m/s, to 1.30 for the traditional ball and to 1.12 for the soft synthetic
# one at 70 m/s (tools/ball_deformed_step.py, guarded by tests/test_solver_step.py).
# 1.2 estimates, stable for the traditional ball, inverted the synthetic ball's elements
# at 30/40 m/s on the ash bat where 0.3 to 1.1 all ran: the default stays 0.85, and
# FEOptions budgets for the deformed ratio. With the springs that budget reaches 1 at
# 1.02 estimates, so TSSFAC_MAX = 1.0 is about the largest step the physics allows. The
# contact springs are sized on their own step (penalty_tssfac), so a step change does not
# change the contact's stiffness (k ~ 1 / dt^2 would make a larger step a softer contact).
CRITICAL_OVER_ESTIMATE = 1.1
TSSFAC_MAX = 1.0


@dataclass(frozen=True)
class FEOptions:
    """Numerical knobs of the ball FE; the defaults are the ones the tests defend."""

    tssfac: float = 0.85  # the step over the elements' estimate L / c (-): see TSSFAC_MAX
    penalty_scale: float = 0.5  # contact spring k = scale * nodal mass / dt_k^2 (LS-DYNA SOFT=1)
    penalty_tssfac: float = 0.85  # dt_k, the step the springs are sized on, over L / c (-)
    bulk_linear: float = 0.06  # LS-DYNA's Q2 default
    bulk_quadratic: float = 1.5  # LS-DYNA's Q1 default (it enters squared)
    hourglass_stiffness: float = 0.05  # of the fully integrated quad's hourglass stiffness
    hourglass_viscosity: float = 0.02  # in rho c A per radian
    gap_fraction: float = 0.002  # starting gap over R
    recede_fraction: float = 0.05  # end: centre receded this fraction of R since last contact
    quiet_steps: int = 20  # end: at least this many steps without contact
    max_time_s: float | None = None  # None: 25 Hertz contact times at Ginf (see _time_limit)
    jacobian_min: float = 0.02  # corner Jacobian / reference area below which we give up
    n_samples: int = 4096  # at most this many history samples

    def __post_init__(self) -> None:
        for name in ("tssfac", "penalty_tssfac"):
            if not 0.0 < getattr(self, name) <= TSSFAC_MAX:
                raise ModelError(f"FEOptions: {name} = {getattr(self, name)!r} must be in "
                                 f"(0, {TSSFAC_MAX:g}]")
        if not 0.0 < self.penalty_scale <= 1.0:
            raise ModelError(f"FEOptions: penalty_scale = {self.penalty_scale!r} must be in (0, 1]")
        # Central differences are stable while (omega dt / 2)^2 < 1. The elements bring at
        # most (tssfac / CRITICAL_OVER_ESTIMATE)^2 of it; a spring on a node of mass m adds
        # k m^-1 dt^2 / 4 = (dt / its own stable step 2 sqrt(m / k))^2 at most: the two
        # together must stay below 1 (at the defaults 0.60 + 0.125).
        spring_step = self.spring_step()
        # > 0: tssfac <= TSSFAC_MAX < CRITICAL_OVER_ESTIMATE, checked above and by a test
        room = 1.0 - (self.tssfac / CRITICAL_OVER_ESTIMATE) ** 2
        if (self.tssfac / spring_step) ** 2 >= room:
            raise ModelError(
                f"FEOptions: tssfac = {self.tssfac!r} with contact springs stable alone to "
                f"2 penalty_tssfac / sqrt(penalty_scale) = {spring_step:.3g} element steps: "
                f"the springs must be stable to at least "
                f"{self.tssfac / math.sqrt(room):.3g} (raise penalty_tssfac or "
                f"lower penalty_scale, or take a smaller tssfac)"
            )
        for name in ("bulk_linear", "bulk_quadratic", "hourglass_stiffness", "hourglass_viscosity"):
            if not getattr(self, name) >= 0.0:
                raise ModelError(f"FEOptions: {name} = {getattr(self, name)!r} must be >= 0")
        if not (self.gap_fraction > 0.0 and self.recede_fraction > 0.0 and self.quiet_steps >= 1):
            raise ModelError("FEOptions: gap_fraction, recede_fraction and quiet_steps must be > 0")
        if not 0.0 <= self.jacobian_min < 1.0 or self.n_samples < 16:
            raise ModelError("FEOptions: need 0 <= jacobian_min < 1 and n_samples >= 16")
        if self.max_time_s is not None and not self.max_time_s > 0.0:
            raise ModelError(f"FEOptions: max_time_s = {self.max_time_s!r} must be > 0 or None")

    def spring_step(self) -> float:
        """The contact springs' own stable step, 2 sqrt(m / k), in element estimates (-)."""
        return 2.0 * self.penalty_tssfac / math.sqrt(self.penalty_scale)

@dataclass(frozen=True)
class EnergyLedger:
    """Where the kinetic energy went (J); residual = in - all the rest."""

    kinetic_in: float  # ball + target at the start (target strain energy included)
    ball_translation: float  # 1/2 M v_com^2 at the end
    ball_internal: float  # strain energy + kinetic energy relative to the COM
    target_rigid: float  # rigid-body modes of the target
    target_vibration: float  # vibration modes of the target
    viscoelastic: float  # dissipated by the Maxwell arms
    bulk_viscosity: float  # dissipated by bulk viscosity (contact is undamped)
    hourglass: float  # work done against hourglass forces (stored + viscous)
    contact: float  # penalty energy still stored (0 once separated)
    structural: float = 0.0  # dissipated by the target's modal damping

    @property
    def residual(self) -> float:
        """Energy in minus every term accounted for (J)."""
        out = (
            self.ball_translation
            + self.ball_internal
            + self.target_rigid
            + self.target_vibration
            + self.viscoelastic
            + self.bulk_viscosity
            + self.hourglass
            + self.contact
            + self.structural
        )
        return self.kinetic_in - out

    def as_dict(self) -> dict[str, float]:
        """Every term and the residual, J."""
        keys = (
            "kinetic_in",
            "ball_translation",
            "ball_internal",
            "target_rigid",
            "target_vibration",
            "viscoelastic",
            "bulk_viscosity",
            "hourglass",
            "contact",
            "structural",
        )
        out = {k: float(getattr(self, k)) for k in keys}
        out["residual"] = float(self.residual)
        return out


@dataclass(frozen=True)
class ImpactResult:
    """One ball impact. Histories (n,) float64 at the sample times t_s (s)."""

    t_s: np.ndarray
    force_N: np.ndarray  # noqa: N815 - contact force, >= 0 compressive
    ball_velocity_m_s: np.ndarray  # ball COM velocity along z (inbound < 0)
    surface_m: np.ndarray  # contact-point displacement w of the target
    final_velocity_m_s: float  # ball COM velocity after the impact (m/s, along z)
    peak_force_N: float  # noqa: N815
    contact_time_s: float  # first to last step with a nonzero contact force
    pulse_width_s: float  # first to last crossing of 1 % of the peak force
    q_final: np.ndarray  # target modal coordinates at the end
    qd_final: np.ndarray
    ledger: EnergyLedger
    steps: int
    n_elements: int
    dt_s: float  # initial (largest) time step
    dt_min_s: float  # smallest time step taken (the compressed ball is stiffer)
    end_time_s: float
    stride: int = field(default=1)  # steps between samples


def _approach_speed(ball: Ball, speed_m_s: float, target: ModalTarget) -> float:
    """Closing speed (m/s) of ball and surface; one clear line if the inputs are impossible."""
    number = isinstance(speed_m_s, int | float) and not isinstance(speed_m_s, bool)
    if not number or not math.isfinite(speed_m_s) or speed_m_s < 0:
        raise ModelError(f"impact speed {speed_m_s!r} m/s is not allowed: use a finite speed >= 0")
    if ball.G0_Pa <= 0 or ball.K_Pa <= 0 or ball.Ginf_Pa <= 0 or ball.Ginf_Pa > ball.G0_Pa:
        raise ModelError(f"ball '{ball.name}': need K > 0 and 0 < Ginf <= G0")
    closing = float(speed_m_s) + target.wd0_m_s
    if not closing > 0.0:
        raise ModelError(
            f"impact speed {speed_m_s!r} m/s with the surface moving at {target.wd0_m_s:g} m/s: "
            "ball and target do not approach"
        )
    if not MIN_CLOSING_M_S <= closing <= MAX_CLOSING_M_S:
        raise ModelError(
            f"ball and target close at {closing:g} m/s: this model takes "
            f"{MIN_CLOSING_M_S:g} to {MAX_CLOSING_M_S:g} m/s"
        )
    return closing


def hertz_contact(ball: Ball, shear_Pa: float, speed_m_s: float) -> tuple[float, float, float]:  # noqa: N803
    """Hertz elastic sphere on a rigid plane: (peak force N, contact time s, compression m)."""
    e_star = ball.youngs_modulus(shear_Pa) / (1.0 - ball.poisson_ratio(shear_Pa) ** 2)
    k = 4.0 / 3.0 * e_star * math.sqrt(ball.radius_m)
    delta = (5.0 * ball.mass_kg * speed_m_s**2 / (4.0 * k)) ** 0.4
    return k * delta**1.5, 2.94 * delta / speed_m_s, delta


def _time_limit(ball: Ball, closing: float, opts: FEOptions) -> float:
    """The max-time guard (s): generous, as it only stops runaway runs, and never more than
    MAX_TIME_S, so that no input makes a run without end."""
    if opts.max_time_s is not None:
        return min(opts.max_time_s, MAX_TIME_S)
    _, t_relaxed, _ = hertz_contact(ball, ball.Ginf_Pa, closing)
    return min(25.0 * t_relaxed + 0.1 * ball.radius_m / closing, MAX_TIME_S)


@dataclass(frozen=True)
class _Prepared:
    """What impact() needs of a ball, mesh and options before the run (arrays read-only):
    the same for every impact of them, so made once (see _prepared)."""

    grid: BallMesh
    par: np.ndarray  # the kernel's material vector
    x0: np.ndarray  # (nn, 2) start coordinates (m), the lowest node just clear of w0
    mass: np.ndarray  # (nn,) lumped nodal masses (kg/rad)
    on_axis: np.ndarray  # (nn,) bool
    ref: np.ndarray  # (ne, N_REF) reference data
    dt0: float  # the first step (s): the elements' estimate times tssfac
    kpen: np.ndarray  # (ns,) contact penalty stiffness (N/m/rad)
    conn: np.ndarray  # chunked connectivity
    runs: np.ndarray  # its corner_runs
    slots: np.ndarray  # node_slots of the connectivity
    ref_chunked: np.ndarray  # chunked reference data
    state0: np.ndarray  # chunked element state of the unstrained ball
    m_ball: float  # the ball's mass (kg) from the lumped nodal masses, 2 pi sum(mass)
    # Writable copies of the kernels' inputs that they only read, handed to run_impact and
    # stored_energy alone: the kernels were compiled for writable arrays (a read-only one
    # would compile them a second time), and one copy here saves nine an impact.
    # impact()'s post-processing reads the read-only fields above.
    kernel_inputs: _KernelInputs


@dataclass(frozen=True)
class _KernelInputs:
    """_Prepared's read-only inputs, writable for the kernels (see _Prepared)."""

    par: np.ndarray
    mass: np.ndarray
    on_axis: np.ndarray
    ref: np.ndarray
    kpen: np.ndarray
    conn: np.ndarray
    runs: np.ndarray
    slots: np.ndarray
    ref_chunked: np.ndarray


# A sweep runs one ball, mesh and options at many points: about 3 ms of set-up an impact
# that depends on nothing else (the bat's surface starts at w0 = 0, so one entry serves).
@lru_cache(maxsize=16)
def _prepared(ball: Ball, mesh: str, opts: FEOptions, w0_m: float) -> _Prepared:
    """The run's set-up for a ball, mesh level, options and starting surface position w0 (m)."""
    grid = ball_mesh(ball.radius_m, mesh)
    par = setup.material_vector(
        ball, grid, opts.bulk_linear, opts.bulk_quadratic, opts.jacobian_min
    )
    x = np.array(grid.nodes, dtype=np.float64)
    x[:, 1] += w0_m + ball.radius_m * (1.0 + opts.gap_fraction)  # lowest node just clear
    mass = grid.lumped_mass(ball.mass_kg)
    on_axis = np.zeros(grid.n_nodes, dtype=np.bool_)
    on_axis[grid.axis] = True
    ref = setup.reference_data(
        x, grid.elements, par, opts.hourglass_stiffness, opts.hourglass_viscosity
    )
    estimate = setup.stable_step(x, grid.elements, ref, par)
    dt0 = opts.tssfac * estimate
    kpen = opts.penalty_scale * mass[grid.surface] / (opts.penalty_tssfac * estimate)**2
    cbar, hist = setup.fresh_state(grid.n_elements)
    conn, ref_chunked = el.chunked_conn(grid.elements), el.chunked(ref)
    runs, slots = el.corner_runs(conn), el.node_slots(grid.elements, grid.n_nodes)
    inputs = _KernelInputs(par.copy(), mass.copy(), on_axis.copy(), ref.copy(), kpen.copy(),
                           conn.copy(), runs.copy(), slots.copy(), ref_chunked.copy())
    prep = _Prepared(grid, par, x, mass, on_axis, ref, dt0, kpen, conn, runs, slots,
                     ref_chunked, el.chunked(np.hstack([cbar, hist])),
                     2.0 * math.pi * mass.sum(), inputs)
    for arr in (par, x, mass, on_axis, ref, kpen, prep.conn, prep.runs, prep.slots,
                prep.ref_chunked, prep.state0):
        arr.setflags(write=False)
    return prep


_DEFAULT_OPTIONS = FEOptions()


@dataclass(frozen=True)
class _Run:
    """What one kernel run left: the final arrays (x^n, v, chunked element state, the
    target's q and qd), the four sample rows, the info vector and the set-up it ran on."""

    x: np.ndarray
    v: np.ndarray
    state: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    bufs: np.ndarray
    info: np.ndarray
    prep: _Prepared


def _run(ball: Ball, speed_m_s: float, target: ModalTarget, mesh: str,
         options: FEOptions | None, t_max_s: float | None = None) -> _Run:
    """One run of the time loop (ballfe_kernels.run_impact) to its end, or to the first step
    at or past t_max_s (s) if given; failures are left in info, not raised."""
    closing = _approach_speed(ball, speed_m_s, target)
    opts = options or _DEFAULT_OPTIONS
    prep = _prepared(ball, mesh, opts, target.w0_m)
    grid, inputs = prep.grid, prep.kernel_inputs
    speed = float(speed_m_s)

    x = prep.x0.copy()
    v = np.zeros_like(x)
    v[:, 1] = -speed
    ctl = np.zeros(kn.N_CTL)
    ctl[kn.C_DT0] = prep.dt0
    ctl[kn.C_TSSFAC] = opts.tssfac
    ctl[kn.C_T_MAX] = _time_limit(ball, closing, opts) if t_max_s is None else t_max_s
    ctl[kn.C_RECEDE] = opts.recede_fraction * ball.radius_m
    ctl[kn.C_QUIET] = opts.quiet_steps

    ne = grid.n_elements
    state = prep.state0.copy()
    q = np.array(target.q0)
    qd = np.array(target.qd0)
    # The four histories as rows of one array: one allocation, and one copy of what the
    # run filled (the kernel writes the samples it takes, so the rest needs no zeros).
    bufs = np.empty((4, opts.n_samples))
    info = np.zeros(kn.N_INFO)
    kn.run_impact(
        x,
        v,
        inputs.mass,
        inputs.on_axis,
        inputs.conn,
        inputs.runs,
        inputs.slots,
        inputs.ref_chunked,
        state,
        inputs.par,
        np.empty(el.N_GEO * el.CHUNK),
        np.empty((el.n_chunks(ne), el.N_OUT * el.CHUNK)),
        ne,
        grid.surface,
        inputs.kpen,
        target.omega_rad_s,
        target.zeta,
        target.phi,
        q,
        qd,
        ctl,
        *bufs,
        info,
    )
    return _Run(x, v, state, q, qd, bufs, info, prep)


def _unchunked_state(state: np.ndarray, ne: int) -> np.ndarray:
    """(ne, N_STATE) element state (Cbar RR, ZZ, TT, RZ, then the Maxwell arm strain h) of
    the kernel's chunked (chunk, column, element) array, in one copy."""
    nc = state.shape[0]
    return np.ascontiguousarray(state.reshape(nc, el.N_STATE, el.CHUNK)
                                .transpose(0, 2, 1).reshape(nc * el.CHUNK, -1)[:ne])


@dataclass(frozen=True)
class MeshState:
    """The ball mesh mid-impact: node coordinates x^n (m), velocities v^(n-1/2) (m/s), each
    element's Cbar and Maxwell arm strain (-), at time t_s (s) after the start."""

    t_s: float
    x: np.ndarray  # (nn, 2)
    v: np.ndarray  # (nn, 2)
    cbar: np.ndarray  # (ne, 4)
    hist: np.ndarray  # (ne, 4)
    dt_min_s: float  # the smallest step the run had taken by then (s)


def state_at(ball: Ball, speed_m_s: float, target: ModalTarget, t_s: float,
             mesh: str = "default", options: FEOptions | None = None) -> MeshState:
    """The mesh at the first step at or past t_s (s) of an impact (as impact() runs it);
    ModelError if the impact is over by then, SolverError if it failed before."""
    if not (isinstance(t_s, int | float) and math.isfinite(t_s) and t_s > 0.0):
        raise ModelError(f"state_at: t = {t_s!r} s must be a finite time > 0")
    run = _run(ball, speed_m_s, target, mesh, options, min(float(t_s), MAX_TIME_S))
    status = int(run.info[kn.I_STATUS])
    if status == 0:
        raise ModelError(f"state_at: the impact was over at {run.info[kn.I_TIME] * 1e3:.3f} ms, "
                         f"before t = {t_s * 1e3:.3f} ms")
    if status not in (2, 4):  # 2 and 4: stopped at the time asked for
        _raise_on_failure(ball, float(speed_m_s), run.info)
    flat = _unchunked_state(run.state, run.prep.grid.n_elements)
    return MeshState(float(run.info[kn.I_TIME]), run.x, run.v, flat[:, :4].copy(),
                     flat[:, 4:].copy(), float(run.info[kn.I_DT_MIN]))


def deformed_steps(ball: Ball, speed_m_s: float, target: ModalTarget, t_s: float,
                   mesh: str = "default") -> tuple[float, float]:
    """(true critical step s, element estimate s) of the mesh at t_s (s) of an impact at the
    default options: ballfe_setup.critical_step and stable_step on state_at's state."""
    opts = _DEFAULT_OPTIONS
    state = state_at(ball, speed_m_s, target, t_s, mesh, opts)
    prep = _prepared(ball, mesh, opts, target.w0_m)
    # The writable copies: a read-only par would compile element_update a second time.
    grid, kin, cells = prep.grid, prep.kernel_inputs, (state.cbar, state.hist)
    estimate = setup.stable_step(state.x, grid.elements, kin.ref, kin.par, state.v, cells)
    true = setup.critical_step(state.x, grid.elements, kin.ref, kin.par, prep.mass,
                               grid.axis, cells)
    return true, estimate


def impact(
    ball: Ball,
    speed_m_s: float,
    target: ModalTarget,
    mesh: str = "default",
    options: FEOptions | None = None,
) -> ImpactResult:
    """Ball at speed_m_s (m/s, toward -z) onto a flat target; raises SolverError if it fails.

    The target is a plane perpendicular to z at the contact point: a bat is treated as
    locally flat. speed_m_s is the ball's speed over the ground; the target's own initial
    velocity is in its modal rates, and the two must close.
    """
    run = _run(ball, speed_m_s, target, mesh, options)
    speed, info, prep = float(speed_m_s), run.info, run.prep
    x, v, state, q, qd, bufs = run.x, run.v, run.state, run.q, run.qd, run.bufs
    grid, inputs = prep.grid, prep.kernel_inputs
    if info[kn.I_STATUS] != 0.0:
        _raise_on_failure(ball, speed, info)

    n = int(info[kn.I_SAMPLES])
    t_s, force, vel, surf = bufs[:, :n].copy()
    mass, m_ball = prep.mass, prep.m_ball
    v_com = 2.0 * math.pi * float(mass @ v[:, 1]) / m_ball
    # The Maxwell arms' history: the state's last four of N_STATE columns.
    hist = np.ascontiguousarray(_unchunked_state(state, grid.n_elements)[:, 4:])
    strain = 2.0 * math.pi * el.stored_energy(x, grid.elements, inputs.ref, hist, inputs.par)
    return ImpactResult(
        t_s=t_s,
        force_N=force,
        ball_velocity_m_s=vel,
        surface_m=surf,
        final_velocity_m_s=v_com,
        peak_force_N=float(info[kn.I_PEAK]),
        contact_time_s=float(info[kn.I_T_LAST] - info[kn.I_T_FIRST]),
        pulse_width_s=pulse_width(t_s, force, 0.01),
        q_final=q,
        qd_final=qd,
        ledger=_ledger(ball, speed, target, mass, m_ball, v_com, v, strain, q, qd, info),
        steps=int(info[kn.I_STEPS]),
        n_elements=grid.n_elements,
        dt_s=prep.dt0,
        dt_min_s=float(info[kn.I_DT_MIN]),
        end_time_s=float(info[kn.I_TIME]),
        stride=int(info[kn.I_STRIDE]),
    )


def pulse_width(t_s: np.ndarray, force_N: np.ndarray, fraction: float) -> float:  # noqa: N803
    """Time (s) from the first up- to the last down-crossing of fraction * peak, interpolated."""
    peak = force_N.max() if force_N.size else 0.0
    if force_N.size < 2 or peak <= 0.0:
        return 0.0
    level = float(fraction * peak)
    above = np.flatnonzero(force_N >= level)
    i, j = int(above[0]), int(above[-1])
    t_up, t_down = float(t_s[i]), float(t_s[j])
    if i > 0:
        t_up = _crossing(level, float(force_N[i - 1]), float(force_N[i]), float(t_s[i - 1]), t_up)
    if j < force_N.size - 1:
        # Read the falling edge backwards, so that the force rises along it too.
        t_down = _crossing(level, float(force_N[j + 1]), float(force_N[j]), float(t_s[j + 1]),
                           t_down)
    return float(t_down - t_up)


def _crossing(level: float, f_below: float, f_at: float, t_below: float, t_at: float) -> float:
    """Time (s) where the force, linear from f_below < level at t_below to f_at >= level at
    t_at, reaches level: np.interp(level, [f_below, f_at], [t_below, t_at])'s arithmetic
    (its slope, then one product and one sum), without building its two arrays."""
    if level == f_at:
        return t_at
    return (t_at - t_below) / (f_at - f_below) * (level - f_below) + t_below


def _ledger(
    ball: Ball,
    speed: float,
    target: ModalTarget,
    mass: np.ndarray,
    m_ball: float,
    v_com: float,
    v: np.ndarray,
    strain_j: float,
    q: np.ndarray,
    qd: np.ndarray,
    info: np.ndarray,
) -> EnergyLedger:
    """The energy ledger from the end state (v^n per radian masses, ball mass m_ball kg and
    centre-of-mass velocity v_com m/s, target modes)."""
    kinetic = math.pi * float(mass @ (v**2).sum(axis=1))
    rigid_in, vib_in = target.initial_energies
    rigid_out, vib_out = target.energies(q, qd)
    return EnergyLedger(
        kinetic_in=0.5 * ball.mass_kg * speed**2 + rigid_in + vib_in,
        ball_translation=0.5 * m_ball * v_com**2,
        ball_internal=kinetic - 0.5 * m_ball * v_com**2 + strain_j,
        target_rigid=rigid_out,
        target_vibration=vib_out,
        viscoelastic=float(info[kn.I_W_VISC]),
        bulk_viscosity=float(info[kn.I_W_BULK]),
        hourglass=float(info[kn.I_W_HG]),
        contact=float(info[kn.I_E_CONTACT]),
        structural=float(info[kn.I_W_DAMP]),
    )


def _raise_on_failure(ball: Ball, speed: float, info: np.ndarray) -> None:
    """Turn a failed run into one clear SolverError."""
    status = int(info[kn.I_STATUS])
    t_ms = info[kn.I_TIME] * 1e3
    where = f"ball '{ball.name}' at {speed:g} m/s"
    if status == 1:
        raise SolverError(
            f"{where}: element {int(info[kn.I_ELEMENT])} of the ball mesh inverted at "
            f"t = {t_ms:.3f} ms; the mesh or the impact speed is too extreme for this model"
        )
    if status == 2:
        raise SolverError(
            f"{where}: the ball had not left the surface after {t_ms:.2f} ms (time limit)"
        )
    if status == 3:
        raise SolverError(f"{where}: the solution became non-finite at t = {t_ms:.3f} ms")
    if status == 4:
        raise SolverError(
            f"{where}: the ball never reached the surface in {t_ms:.2f} ms (does the target "
            "move away faster than the ball?)"
        )
