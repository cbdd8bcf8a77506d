"""Ball FE against physics: a sphere's breathing mode, Hertz, momentum, modal coupling."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.optimize import brentq
from scipy.special import spherical_jn

from solver import ballfe_element as el
from solver import ballfe_setup as setup
from solver.ball import load_ball
from solver.ballfe import CRITICAL_OVER_ESTIMATE, TSSFAC_MAX, FEOptions, hertz_contact, impact
from solver.ballmesh import ball_mesh
from solver.errors import ModelError, SolverError
from solver.target import ModalTarget, free_mass, rigid_wall

TRADITIONAL = load_ball("traditional")
SYNTHETIC = load_ball("synthetic")


def elastic(ball):  # noqa: ANN001, ANN201 - test helper
    """The ball with its shear modulus frozen at G0 (no relaxation)."""
    return dataclasses.replace(ball, Ginf_Pa=ball.G0_Pa)


def breathing_period(ball, radius: float, rho: float) -> float:  # noqa: ANN001
    """Exact period (s) of a solid sphere's fundamental radial mode (Love, n = 0)."""
    lam = ball.K_Pa - 2.0 / 3.0 * ball.G0_Pa
    mu = ball.G0_Pa
    c_p = math.sqrt((lam + 2 * mu) / rho)

    def sigma_rr(x: float) -> float:  # traction-free surface, u_r = j1(k r)
        return (lam + 2 * mu) * x * spherical_jn(1, x, derivative=True) + 2 * lam * spherical_jn(
            1, x
        )

    xi = brentq(sigma_rr, 1.0, 4.5)
    return 2 * math.pi * radius / (xi * c_p)


def test_free_breathing_mode_period() -> None:
    # Checks stiffness (K and G, hoop row included), lumped mass and time stepping without
    # contact. Period by zero crossings of the mean radial velocity. Tolerance 1.5 %: the
    # one-point quads and lumped mass shift the period by under 1 % even on the coarse mesh
    # (found 0.4-0.5 % on all three), and a wrong hoop term or mass scaling gives 10 %+.
    ball = elastic(TRADITIONAL)
    mesh = ball_mesh(ball.radius_m, "coarse")
    opts = FEOptions(bulk_linear=0.0, bulk_quadratic=0.0, hourglass_viscosity=0.0)
    par = setup.material_vector(ball, mesh, 0.0, 0.0, opts.jacobian_min)
    x = np.array(mesh.nodes)
    ref = setup.reference_data(x, mesh.elements, par, opts.hourglass_stiffness, 0.0)
    cbar, hist = setup.fresh_state(mesh.n_elements)
    mass = mesh.lumped_mass(ball.mass_kg)
    v = 0.5 * x / ball.radius_m  # 0.5 m/s at the surface, mostly the fundamental
    f = np.zeros_like(x)
    dt = 0.85 * setup.stable_step(x, mesh.elements, ref, par)
    period = breathing_period(ball, ball.radius_m, par[el.P_RHO0])
    radial, dt_prev = [], 0.0
    for _ in range(int(2.6 * period / dt)):
        bad, _, _ = el.element_forces(x, v, dt_prev, mesh.elements, ref, cbar, hist, par, f)
        assert bad < 0
        acc = f / mass[:, None]
        acc[mesh.axis, 0] = 0.0
        v += 0.5 * (dt_prev + dt) * acc
        x += dt * v
        dt_prev = dt
        radial.append(float(np.sum(mass * np.sum(v * x, axis=1))))
    s = np.array(radial)
    crossings = np.flatnonzero(np.sign(s[1:]) != np.sign(s[:-1]))
    times = crossings + s[crossings] / (s[crossings] - s[crossings + 1])
    measured = 2 * np.mean(np.diff(times)) * dt
    assert measured == pytest.approx(period, rel=0.015)


def test_hertz_elastic_ball_on_rigid_wall() -> None:
    # Traditional ball frozen at G0, 1 m/s: delta/R = 1.5 %, Hertz's patch ~4.6 mm radius
    # (4 surface nodes of the default mesh). Hertz is the half-space limit; a finite ball is
    # stiffer, because a half-space under a point load still moves F (3-2nu)/(4 pi G R) at
    # depth R (~9 % of delta here), while the ball's centre sits at depth R. Refined meshes
    # converge to F +4.4 %, T -2.9 % at this delta/R, falling to +1.2 % at 0.1 m/s. Bands: that
    # offset with its sign, plus 2.5 % for the default mesh.
    ball = elastic(TRADITIONAL)
    f_hertz, t_hertz, _ = hertz_contact(ball, ball.G0_Pa, 1.0)
    run = impact(ball, 1.0, rigid_wall())
    assert 0.0 < run.peak_force_N / f_hertz - 1.0 < 0.07
    assert -0.055 < run.contact_time_s / t_hertz - 1.0 < 0.01


@pytest.mark.slow
def test_hertz_is_the_low_speed_limit() -> None:
    # The finite-ball offset shrinks with delta/R ~ v^0.8: at 0.3 m/s it must be well under
    # that at 3 m/s (about 2 % against 8-9 % on the fine mesh).
    ball = elastic(TRADITIONAL)
    offsets = []
    for speed in (0.3, 3.0):
        f_hertz, _, _ = hertz_contact(ball, ball.G0_Pa, speed)
        offsets.append(impact(ball, speed, rigid_wall(), mesh="fine").peak_force_N / f_hertz - 1)
    assert abs(offsets[0]) < 0.5 * offsets[1]


@pytest.mark.parametrize(
    ("ball", "speed"), [(TRADITIONAL, 3.0), (SYNTHETIC, 3.0), (TRADITIONAL, 26.8)]
)
def test_elastic_ball_rebounds_almost_fully(ball, speed: float) -> None:  # noqa: ANN001
    # Without relaxation only ringing of the ball (and a little bulk and hourglass viscosity)
    # keeps energy; Tc/T_ring is 3 or more here, so 1 - e^2 should stay a few % at most.
    run = impact(elastic(ball), speed, rigid_wall())
    assert run.final_velocity_m_s / speed > 0.97


def test_free_mass_momentum_and_impulse() -> None:
    # Ball and mass take the same impulse F dt every step: momentum is conserved to round-off,
    # and the recorded force (every step here) integrates to the ball's change of momentum.
    m, big = TRADITIONAL.mass_kg, 1.0
    target = free_mass(big)
    run = impact(TRADITIONAL, 27.0, target)
    v_mass = float(target.phi @ run.qd_final)
    p_in = -m * 27.0
    assert (m * run.final_velocity_m_s + big * v_mass - p_in) / p_in == pytest.approx(0, abs=1e-12)
    assert run.stride == 1
    t = run.t_s
    widths = np.diff(np.concatenate([[t[0]], 0.5 * (t[1:] + t[:-1]), [t[-1]]]))
    assert np.sum(run.force_N * widths) == pytest.approx(
        m * (run.final_velocity_m_s + 27.0), rel=1e-9
    )
    assert np.all(run.force_N >= 0.0) and run.force_N[0] == 0.0 and run.force_N[-1] == 0.0
    assert run.ball_velocity_m_s[0] == pytest.approx(-27.0)
    assert run.ball_velocity_m_s[-1] == pytest.approx(run.final_velocity_m_s)


@pytest.mark.parametrize(("ball_speed", "mass_speed"), [(27.0, 20.0), (0.0, 30.0)])
def test_moving_mass_strikes_the_ball(ball_speed: float, mass_speed: float) -> None:
    # A bat-like 0.9 kg mass moving +z into the ball (also a ball at rest). Only relative
    # motion matters to the ball, so the COR must equal that of the same closing speed in the
    # mass's frame; momentum is conserved to round-off and the ledger (target energy in
    # included) closes to 1 %.
    big, m = 0.9, TRADITIONAL.mass_kg
    target = free_mass(big, velocity_m_s=mass_speed)
    run = impact(TRADITIONAL, ball_speed, target)
    v_mass = float(target.phi @ run.qd_final)
    p_in = -m * ball_speed + big * mass_speed
    assert m * run.final_velocity_m_s + big * v_mass == pytest.approx(p_in, rel=1e-12, abs=1e-12)
    ledger = run.ledger
    assert ledger.kinetic_in == pytest.approx(0.5 * m * ball_speed**2 + 0.5 * big * mass_speed**2)
    assert abs(ledger.residual) < 0.01 * ledger.kinetic_in
    closing = ball_speed + mass_speed
    at_rest = impact(TRADITIONAL, closing, free_mass(big))
    cor_at_rest = (
        at_rest.final_velocity_m_s - float(free_mass(big).phi @ at_rest.qd_final)
    ) / closing
    assert (run.final_velocity_m_s - v_mass) / closing == pytest.approx(cor_at_rest, rel=2e-3)


def test_heavy_free_mass_is_a_wall() -> None:
    # A 1000 kg mass recoils at 0.03 % of the ball's speed: the COR must match the fixed
    # wall's to 0.2 % (reduced mass 0.99985 m).
    wall = impact(TRADITIONAL, 27.0, rigid_wall()).final_velocity_m_s / 27.0
    target = free_mass(1000.0)
    run = impact(TRADITIONAL, 27.0, target)
    cor = (run.final_velocity_m_s - float(target.phi @ run.qd_final)) / 27.0
    assert cor == pytest.approx(wall, rel=2e-3)


def test_vibrating_target_follows_duhamel() -> None:
    # One 800 Hz mode of 0.5 kg (period ~ contact time, so it rings). Its end state must be
    # the exact response to the recorded force, held constant between the midpoints of the
    # sample times (the kernel's rule): q(T) = the free responses to constant forces chained
    # interval by interval, to round-off.
    omega, phi = 2 * math.pi * 800.0, 1 / math.sqrt(0.5)
    target = ModalTarget([omega], [phi], [0.0], [0.0], [False])
    run = impact(TRADITIONAL, 27.0, target)
    assert run.stride == 1
    t = run.t_s
    edges = np.concatenate([[t[0]], 0.5 * (t[1:] + t[:-1]), [t[-1]]])
    q, qd = 0.0, 0.0
    for k in range(t.size):
        h, g = edges[k + 1] - edges[k], -phi * run.force_N[k]
        qp = g / omega**2
        q, qd = (
            qp + (q - qp) * math.cos(omega * h) + qd / omega * math.sin(omega * h),
            -(q - qp) * omega * math.sin(omega * h) + qd * math.cos(omega * h),
        )
    assert run.q_final[0] == pytest.approx(q, rel=1e-8)
    assert run.qd_final[0] == pytest.approx(qd, rel=1e-8)
    assert run.ledger.target_vibration > 0.01 * run.ledger.kinetic_in


def test_mesh_refinement_changes_cor_little() -> None:
    # Traditional ball, 27 m/s, rigid wall: default to fine (2.6x the elements) moves the
    # COR by 0.3 %; 1 % is the requirement.
    cors = [
        impact(TRADITIONAL, 27.0, rigid_wall(), mesh=m).final_velocity_m_s
        for m in ("default", "fine")
    ]
    assert cors[1] == pytest.approx(cors[0], rel=0.01)


def test_history_decimation_keeps_uniform_stride() -> None:
    run = impact(TRADITIONAL, 27.0, rigid_wall(), options=FEOptions(n_samples=64))
    assert run.stride > 1 and run.t_s.size <= 64
    assert np.all(np.diff(run.t_s) > 0)
    assert run.steps > run.t_s.size


def test_absurd_impact_raises() -> None:
    # Synthetic ball (G0 = 2 MPa, shear waves at 53 m/s) at 200 m/s: elements fold within
    # 0.1 ms. The solver must say so rather than return a number.
    with pytest.raises(SolverError, match="synthetic.*inverted.*too extreme"):
        impact(SYNTHETIC, 200.0, rigid_wall())


@pytest.mark.parametrize("speed", [0.0, -3.0, math.nan, math.inf, True])
def test_bad_speed_is_a_model_error(speed: float) -> None:
    with pytest.raises(ModelError, match="impact speed"):
        impact(TRADITIONAL, speed, rigid_wall())


def test_log_and_iso_match_libm() -> None:
    # The element loop's own ln J and J^(-2/3) (arithmetic, so that it vectorises) against
    # libm over the whole range it accepts. Bound 4 ulp (~9e-16 relative): the series are
    # truncated below 1e-18 and Horner's rounding adds a few ulp; a wrong coefficient or
    # range step shows up as 1e-10 or worse.
    import numba

    @numba.njit
    def both(j: float) -> tuple[float, float]:
        return el.log_and_iso(j)

    lo, hi = 1.0 / el.LOG_RANGE, el.LOG_RANGE
    for j in np.concatenate([np.geomspace(lo, hi, 4001), np.linspace(0.5, 2.0, 4001)]):
        ln_j, iso = both(float(j))
        assert abs(ln_j - math.log(j)) <= 9e-16 * max(abs(math.log(j)), 1.0)
        assert iso == pytest.approx(j ** (-2.0 / 3.0), rel=9e-16)


@pytest.mark.parametrize("bad_value", [math.nan, math.inf])
def test_non_finite_node_makes_its_element_degenerate(bad_value: float) -> None:
    # A node at NaN or inf must report the first element that holds it, not pass as sound:
    # the soundness test relies on NaN failing every comparison (the reason the kernels'
    # fastmath, ballfe_element.FAST, leaves out nnan and ninf).
    mesh = ball_mesh(TRADITIONAL.radius_m, "coarse")
    par = setup.material_vector(TRADITIONAL, mesh, 0.06, 2.25, 0.02)
    x = np.array(mesh.nodes)
    ref = setup.reference_data(x, mesh.elements, par, 0.05, 0.02)
    cbar, hist = setup.fresh_state(mesh.n_elements)
    node = int(mesh.elements[mesh.n_elements // 2, 2])
    x[node, 1] = bad_value
    bad, _, _ = el.element_forces(x, np.zeros_like(x), 0.0, mesh.elements, ref, cbar, hist,
                                  par, np.zeros_like(x))
    assert bad == int(np.flatnonzero((mesh.elements == node).any(axis=1))[0])


@pytest.mark.parametrize("level", ["coarse", "default", "fine"])
@pytest.mark.parametrize("ball", ["traditional", "synthetic"])
def test_element_step_is_below_the_true_critical_step(level: str, ball: str) -> None:
    # The step is tssfac times the element estimate L / (Q + sqrt(Q^2 + c^2)); it is stable
    # only below 2 / omega_max of the assembled mesh. At rest (Q = 0) the true critical step
    # is 1.52 (fine) to 1.69 (coarse) times the estimate: the hoop term in L and the lumped
    # mass make it conservative. In a hard impact the ratio falls (to 1.12 for the synthetic
    # ball at 60 m/s: ballfe.CRITICAL_OVER_ESTIMATE), so at rest it must be well above that:
    # above 1.5, and the default step (0.85) at most 0.6 of critical there. Below 2.5: a
    # wrong mass or stiffness scale shows as a factor of sqrt(2) or more.
    b = load_ball(ball)
    mesh, par, x, ref = setup.mesh_at_rest(b, level, FEOptions())
    estimate = setup.stable_step(x, mesh.elements, ref, par)
    ratio = setup.critical_step(x, mesh.elements, ref, par, mesh.lumped_mass(b.mass_kg),
                                mesh.axis) / estimate
    assert 1.5 < ratio < 2.5
    assert TSSFAC_MAX < CRITICAL_OVER_ESTIMATE < ratio
    assert FEOptions().tssfac / ratio <= 0.6


def test_repeated_impacts_share_set_up_the_kernel_leaves_alone() -> None:
    # impact() hands run_impact and stored_energy writable copies of the ball's set-up,
    # made once and shared by every impact of that ball, mesh and options: the kernels
    # only read them. After impacts they still equal the read-only originals, and a second
    # impact is the first to the bit.
    from solver.ballfe import _DEFAULT_OPTIONS, _prepared

    first = impact(TRADITIONAL, 25.0, rigid_wall(), mesh="coarse")
    second = impact(TRADITIONAL, 25.0, rigid_wall(), mesh="coarse")
    assert second.final_velocity_m_s == first.final_velocity_m_s
    assert np.array_equal(second.force_N, first.force_N)
    prep = _prepared(TRADITIONAL, "coarse", _DEFAULT_OPTIONS, 0.0)
    for name in ("par", "mass", "on_axis", "ref", "kpen", "conn", "runs", "slots",
                 "ref_chunked"):
        assert np.array_equal(getattr(prep.kernel_inputs, name), getattr(prep, name)), name


def test_node_major_scatter_is_the_element_order_sum() -> None:
    # element_scatter sums each node's element forces node by node from node_slots; it must
    # be a scatter of += in element order to the bit (the order the kernel's sums always
    # had, so the guarded impacts do not move), O_ZERO slots adding nothing. Random out
    # rows stand in for element forces: any wrong or missing slot changes a sum.
    mesh = ball_mesh(TRADITIONAL.radius_m, "default")
    ne, nn = mesh.n_elements, mesh.n_nodes
    rng = np.random.default_rng(3)
    out = rng.standard_normal((el.n_chunks(ne), el.N_OUT * el.CHUNK))
    out[:, el.O_ZERO * el.CHUNK:(el.O_ZERO + 1) * el.CHUNK] = 0.0
    out[:, el.O_OK * el.CHUNK:(el.O_OK + 1) * el.CHUNK] = 1.0
    expected = np.zeros((2, nn))
    for e, nodes in enumerate(mesh.elements):
        row, j = out[e // el.CHUNK], e % el.CHUNK
        for c, a in enumerate(nodes):
            expected[0, a] += row[(el.O_NR0 + c) * el.CHUNK + j]
            expected[1, a] += row[(el.O_NZ0 + c) * el.CHUNK + j]
    f = np.full((2, nn), np.nan)
    bad, _, _ = el.element_scatter(ne, el.node_slots(mesh.elements, nn), out, f)
    assert bad == -1
    assert np.array_equal(f, expected)


def test_node_slots_refuse_a_node_in_too_many_elements() -> None:
    # Five quads around one node (a mesh ballmesh never makes) do not fit MAX_VALENCE = 4.
    fan = np.array([[0, k, k + 5, k % 5 + 1] for k in range(1, 6)])
    with pytest.raises(ValueError, match="appears 5 times"):
        el.node_slots(fan, 11)


def test_gather_by_runs_is_the_indirect_gather() -> None:
    # element_update gathers a group of 4 elements' corner nodes by vector loads when
    # corner_runs says they are consecutive, else by indirect loads: both paths must give
    # the same element update to the bit. Random node velocities (some elements squeezed)
    # on the default mesh, whose groups are ~80 % runs; all groups NO_RUN is the reference.
    # The meshes' element counts are multiples of 4; one element fewer puts real elements and
    # padding in one group (decided NO_RUN by its node numbers), which must agree too.
    mesh, par, x, ref = setup.mesh_at_rest(TRADITIONAL, "default", FEOptions())
    v = 0.1 * np.random.default_rng(2).standard_normal(x.shape)
    for ne in (mesh.n_elements, mesh.n_elements - 1):
        conn = el.chunked_conn(mesh.elements[:ne])
        runs = el.corner_runs(conn)
        assert 0 < np.count_nonzero(runs != el.NO_RUN) < runs.size
        results = []
        for r in (runs, np.full_like(runs, el.NO_RUN)):
            state = el.chunked(np.hstack(setup.fresh_state(ne)))
            out = np.zeros((el.n_chunks(ne), el.N_OUT * el.CHUNK))
            powers = el.element_update(
                np.ascontiguousarray(x[:, 0]), np.ascontiguousarray(x[:, 1]),
                np.ascontiguousarray(v[:, 0]), np.ascontiguousarray(v[:, 1]), 1e-7, conn, r,
                el.chunked(ref[:ne]), state, par, np.empty(el.N_GEO * el.CHUNK), out, ne)
            results.append((powers, state, out))
        assert results[0][0] == results[1][0]
        assert np.array_equal(results[0][1], results[1][1])
        assert np.array_equal(results[0][2], results[1][2])


def test_pulse_width_crossings_are_np_interps() -> None:
    # The edge crossings are np.interp's arithmetic on two points, to the bit: random rising
    # edges (below the level, then at or above it), the level exactly at the upper end too.
    from solver.ballfe import _crossing

    rng = np.random.default_rng(11)
    for _ in range(2000):
        f_below = float(rng.uniform(0.0, 1e3))
        f_at = f_below + float(rng.uniform(1e-9, 1e3))
        level = float(rng.choice([f_at, f_below + (f_at - f_below) * rng.uniform(1e-6, 1.0)]))
        t_below = float(rng.uniform(0.0, 1e-3))
        t_at = t_below + float(rng.uniform(1e-9, 1e-6))
        if level <= f_below:
            continue
        expected = float(np.interp(level, [f_below, f_at], [t_below, t_at]))
        assert _crossing(level, f_below, f_at, t_below, t_at) == expected
