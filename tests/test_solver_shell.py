"""The barrel as a Flügge shell: frequencies against Flügge's operators solved here, coupling."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from solver.bat import bat_from_table, load_bat
from solver.batmodal import bat_modal
from solver.catalogue import resolve
from solver.errors import ModelError
from solver.fields import read_toml
from solver.inertia import mass_properties
from solver.shell import Cylinder, frequency_parameter, local_compliance

# Flügge's equations of motion for a thin cylinder, as Leissa writes them (A. W. Leissa,
# Vibration of Shells, NASA SP-288, 1973, ch. 2: the Donnell-Mushtari operator, eq. 2.1,
# plus Flügge's modifying operator, eq. 2.4), in x = s/R, theta and k = h^2 / (12 R^2),
# w positive inward, each term (coefficient, d/dx order, d/dtheta order):
#   row u:  u: 1 [2,0] + (1-nu)/2 (1+k) [0,2]      v: (1+nu)/2 [1,1]
#           w: nu [1,0] - k [3,0] + k (1-nu)/2 [1,2]
#   row v:  u: (1+nu)/2 [1,1]                      v: (1-nu)/2 (1+3k) [2,0] + 1 [0,2]
#           w: 1 [0,1] - k (3-nu)/2 [2,1]
#   row w:  u: nu [1,0] - k [3,0] + k (1-nu)/2 [1,2]
#           v: 1 [0,1] - k (3-nu)/2 [2,1]
#           w: 1 + k ([4,0] + 2 [2,2] + [0,4] + 2 [0,2] + 1)
# and the inertia gamma d2/dt2 (gamma = rho (1 - nu^2) R^2 / E) on the right of rows u and v,
# on the left (with +) of row w. The test applies these operators term by term to the
# simply supported modes u = A cos(lam x) cos(n th), v = B sin(lam x) sin(n th),
# w = C sin(lam x) cos(n th), each derivative taken exactly (d^p/dx^p cos(lam x) =
# lam^p cos(lam x + p pi/2)) at a generic point, and solves the 3x3 characteristic
# determinant with numpy: an exact solution of Flügge's theory that shares no code and no
# hand reduction with solver/shell.py (which writes the reduced matrix out by hand).
TOLERANCE = 0.03  # the 3 % (thin-shell theories differ by less at these h/R)
EXACT = 1e-6  # both sides solve Flügge's theory exactly (they agree to 2e-12): a dropped
# Flügge term moves some frequency by 0.2 % (C13's k term) to 24 % (C33's), far above this


def _flugge_operator(nu: float, k: float) -> dict[tuple[int, int], list[tuple[float, int, int]]]:
    """Leissa's Flügge operator: (row, column) -> terms (coefficient, x order, theta order)."""
    a, b = 0.5 * (1 - nu), 0.5 * (1 + nu)
    coupling_uw = [(nu, 1, 0), (-k, 3, 0), (k * a, 1, 2)]
    coupling_vw = [(1.0, 0, 1), (-k * 0.5 * (3 - nu), 2, 1)]
    return {
        (0, 0): [(1.0, 2, 0), (a * (1 + k), 0, 2)], (0, 1): [(b, 1, 1)], (0, 2): coupling_uw,
        (1, 0): [(b, 1, 1)], (1, 1): [(a * (1 + 3 * k), 2, 0), (1.0, 0, 2)],
        (1, 2): coupling_vw, (2, 0): coupling_uw, (2, 1): coupling_vw,
        (2, 2): [(1.0, 0, 0), (k, 4, 0), (2 * k, 2, 2), (k, 0, 4), (2 * k, 0, 2), (k, 0, 0)],
    }


def _flugge_roots(lam: float, n: int, nu: float, k: float,
                  point: tuple[float, float]) -> np.ndarray:
    """The three Delta roots of Flügge's determinant for (lam, n), operators applied at a point."""
    x0, th0 = point
    # (trig along x, trig around) of u, v, w; a phase shift of pi/2 per derivative
    shapes = ((math.cos, math.cos), (math.sin, math.sin), (math.sin, math.cos))

    def term(j: int, p: int, q: int) -> float:
        fx, ft = shapes[j]
        px = 0.0 if fx is math.cos else -0.5 * math.pi  # sin(z) = cos(z - pi/2)
        pt = 0.0 if ft is math.cos else -0.5 * math.pi
        return (lam**p * math.cos(lam * x0 + px + p * 0.5 * math.pi)
                * n**q * math.cos(n * th0 + pt + q * 0.5 * math.pi))

    op = _flugge_operator(nu, k)
    stiff = np.zeros((3, 3))
    for (i, j), terms in op.items():
        basis = term(i, 0, 0)  # each row's own mode function: the residual is proportional to it
        stiff[i, j] = sum(c * term(j, p, q) for c, p, q in terms) / basis
    # L X = -Delta X in rows u, v (inertia on the right) and L X = +Delta X in row w
    return np.sort(np.linalg.eigvals(np.diag([-1.0, -1.0, 1.0]) @ stiff).real)


def test_operator_ansatz_separates() -> None:
    # The simply supported modes solve the operator at every point: two points, one matrix.
    a = _flugge_roots(math.pi / 5, 3, 0.3, 1e-3, (0.31, 0.17))
    b = _flugge_roots(math.pi / 5, 3, 0.3, 1e-3, (1.13, 0.71))
    assert a == pytest.approx(b, rel=1e-9)


@pytest.mark.parametrize("l_over_r, h_over_r", [(20.0, 0.01), (5.0, 0.05), (3.0, 0.1),
                                                (1.0, 0.02)])
def test_flugge_against_the_operator_solution(l_over_r: float, h_over_r: float) -> None:
    # n = 2-8, m = 1-5 (the orders the solver keeps), nu = 0.3 (aluminum's), from a long
    # thin cylinder to the bats' barrels (L/R 5-9, h/R ~0.1).
    k = h_over_r**2 / 12.0
    for n in range(2, 9):
        for m in range(1, 6):
            lam = m * math.pi / l_over_r
            exact = _flugge_roots(lam, n, 0.3, k, (0.37, 0.23))
            assert exact[0] > 0.0
            delta, _ = frequency_parameter(lam, n, 0.3, k)
            assert math.sqrt(delta) == pytest.approx(math.sqrt(exact[0]), rel=EXACT), (n, m)


def _love_energy_root(lam: float, n: int, nu: float, k: float) -> float:
    """Lowest Delta of Love's first-approximation theory, from the strain energy."""
    # Love's strains and changes of curvature (Leissa, SP-288, 2.2; w outward, x = s/R):
    # eps_x = u,x; eps_th = v,th + w; gamma = v,x + u,th; kappa_x = -w,xx;
    # kappa_th = v,th - w,thth; tau = v,x - w,xth. On the simply supported modes each is
    # (a row over A, B, C) x one trig product whose square averages 1/4 over the shell, as do
    # u^2, v^2, w^2: the energies are quadratic forms and Delta the eigenvalues of K.
    ex, et, g = np.array([-lam, 0, 0]), np.array([0, n, 1.0]), np.array([-n, lam, 0])
    kx, kt, tw = np.array([0, 0, lam**2]), np.array([0, n, n**2]), np.array([0, lam, lam * n])

    def plane(a: np.ndarray, b: np.ndarray, shear: np.ndarray, twist: float) -> np.ndarray:
        return (np.outer(a, a) + np.outer(b, b) + nu * (np.outer(a, b) + np.outer(b, a))
                + twist * np.outer(shear, shear))

    stiff = plane(ex, et, g, 0.5 * (1 - nu)) + k * plane(kx, kt, tw, 2 * (1 - nu))
    return float(np.linalg.eigvalsh(stiff)[0])


def test_flugge_within_3_percent_of_loves_theory() -> None:
    # Another thin-shell theory by another route (energy, not equations of motion): the
    # issue's 3 % bounds the theories' spread at these h/R (the largest gap here is 0.6 %,
    # n = 3, m = 3 at L/R = 5, h/R = 0.1, where the bending terms differ most).
    for l_over_r, h_over_r in ((20.0, 0.01), (5.0, 0.05), (5.0, 0.1), (8.0, 0.1)):
        k = h_over_r**2 / 12.0
        for n in range(2, 9):
            for m in range(1, 6):
                lam = m * math.pi / l_over_r
                love = math.sqrt(_love_energy_root(lam, n, 0.3, k))
                flugge = math.sqrt(frequency_parameter(lam, n, 0.3, k)[0])
                assert flugge == pytest.approx(love, rel=TOLERANCE), (l_over_r, h_over_r, n, m)


def test_long_cylinder_is_rayleighs_ring() -> None:
    # lam -> 0: the inextensional ring, Delta = k n^2 (n^2 - 1)^2 / (n^2 + 1) (Rayleigh,
    # Theory of Sound, 1877). At lam = 1e-3 the membrane term is ~1e-12 of it.
    k = 0.05**2 / 12.0
    for n in (2, 3, 4, 5):
        ring = k * n**2 * (n**2 - 1) ** 2 / (n**2 + 1)
        assert frequency_parameter(1e-3, n, 0.3, k)[0] == pytest.approx(ring, rel=TOLERANCE)


def test_large_n_tends_to_donnell_closed_form() -> None:
    # Donnell-Mushtari's flexural root, Delta = (1 - nu^2) lam^4 / (lam^2 + n^2)^2
    # + k (lam^2 + n^2)^2, is good where n^2 >> 1 (Flügge's terms differ by O(1/n^2):
    # 2 % at n = 10); h/R = 0.02, L/R = 3.
    lam, k, nu = math.pi / 3.0, 0.02**2 / 12.0, 0.3
    for n in (10, 12, 14):
        s = lam**2 + n**2
        donnell = (1 - nu**2) * lam**4 / s**2 + k * s**2
        assert frequency_parameter(lam, n, nu, k)[0] == pytest.approx(donnell, rel=TOLERANCE)


def test_modal_mass_of_a_pure_radial_mode() -> None:
    # With A = B = 0 the generalised mass referred to w is the shell's mass / 4
    # (sin^2 along and cos^2 around each average 1/2).
    cyl = Cylinder(0.03, 0.003, 0.2, 70e9, 2800.0, 0.3)
    shell_mass = 2800.0 * 0.003 * 2 * math.pi * 0.03 * 0.2
    assert cyl.modal_mass(np.array([0.0, 0.0, 1.0])) == pytest.approx(shell_mass / 4, rel=1e-12)


def test_shell_coupling_keeps_mass_and_gives_the_21_frequency() -> None:
    bat = load_bat("aluminum")
    modal = bat_modal(bat, 0.70)
    assert modal.shell is not None and len(modal.shell.modes) >= 4
    # The shell coordinates move no centre of mass: the model's MOI is the bat's.
    assert modal.moi_kgm2 == pytest.approx(mass_properties(bat).moi_pivot_kgm2, rel=1e-3)
    assert modal.hoop_freq_hz == pytest.approx(modal.shell.freq21_hz)
    # Every shell mode is in the target at its own frequency, seen through psi / sqrt(M).
    omega = set(np.round(modal.omega, 3))
    for md in modal.shell.modes:
        assert round(2 * math.pi * md.freq_hz, 3) in omega
    # Off the barrel (the taper) there is no trampoline.
    assert not bat_modal(bat, 0.45).shell.modes


def test_larger_patch_excites_high_orders_less() -> None:
    bat = load_bat("aluminum")
    small = bat_modal(replace(bat, contact_patch_m=0.005), 0.70).shell
    large = bat_modal(replace(bat, contact_patch_m=0.025), 0.70).shell
    # Averaging cos(n theta) over a wider patch cancels more of it: less local compliance.
    assert local_compliance(large) < local_compliance(small)


def test_barrel_model_key_checked(tmp_path) -> None:
    data = read_toml(resolve("bats", "aluminum"))
    with pytest.raises(ModelError, match="barrel_model"):
        bat_from_table({**data, "barrel_model": "drum"}, "x.toml", tmp_path)
    ring = bat_from_table({**data, "barrel_model": "ring"}, "x.toml", tmp_path)
    assert ring.barrel_model == "ring"


def test_damped_modal_step_against_an_ode_solver() -> None:
    # q'' + 2 zeta w q' + w^2 q = g, g constant, integrated by scipy to 1e-12 (independent
    # of the closed form the kernel uses); 2 kHz, zeta = 0.05, 20 steps of 10 us.
    from scipy.integrate import solve_ivp

    from solver.ballfe_kernels import modal_advance, modal_coefficients

    omega, zeta, phi, force, h = 2 * math.pi * 2000.0, 0.05, 0.8, 900.0, 1e-5
    arrays = [np.empty(1) for _ in range(5)]
    modal_coefficients(np.array([omega]), np.array([zeta]), h, *arrays)
    q, qd = np.array([1e-4]), np.array([0.5])
    start = (q[0], qd[0])
    for _ in range(20):
        modal_advance(np.array([omega]), np.array([phi]), q, qd, force, *arrays, q, qd)
    g = -phi * force
    sol = solve_ivp(lambda t, y: [y[1], g - 2 * zeta * omega * y[1] - omega**2 * y[0]],
                    (0.0, 20 * h), start, rtol=1e-12, atol=1e-15)
    assert q[0] == pytest.approx(sol.y[0, -1], rel=1e-8)
    assert qd[0] == pytest.approx(sol.y[1, -1], rel=1e-8)


def test_ledger_closes_with_barrel_damping() -> None:
    # A loss factor 2000 times the alloy's makes the shell modes' dissipation a visible
    # ledger line; every joule in is still accounted for within the suite's 0.1 %.
    from solver.ball import load_ball
    from solver.batimpact import bat_impact

    bat = load_bat("aluminum")
    lossy = replace(bat, material=replace(bat.material, loss_factor=0.2))
    e = bat_impact(lossy, load_ball("traditional"), 0.75, 30.0, 30.0, mesh="coarse").energy
    # The damping line is larger than the closure bound, so a lost term would show.
    assert e["dissipated_structural_J"] > 1e-3 * e["kinetic_in_J"]
    assert abs(e["residual_J"]) < 1e-3 * e["kinetic_in_J"]
    print(f"structural {e['dissipated_structural_J']:.3f} J of {e['kinetic_in_J']:.1f} J")  # noqa: T201


def test_barrel_without_a_cylinder_has_no_shell_modes() -> None:
    # A profile whose largest diameter is one point (no cylindrical barrel): no trampoline,
    # and no warning from averaging over an empty span.
    bat = load_bat("aluminum")
    xs, ds = list(bat.profile_x_m), list(bat.profile_d_m)
    ds = [d if x < 0.7 else d - 0.01 * (x - 0.7) for x, d in zip(xs, ds, strict=True)]
    peaked = replace(bat, profile_x_m=(*xs[:-3], 0.7, *xs[-3:]),
                     profile_d_m=(*ds[:-3], max(ds) + 1e-3, *ds[-3:]))
    modal = bat_modal(peaked, 0.70)
    assert modal.shell is not None and not modal.shell.modes
    assert modal.hoop_freq_hz is None


def test_a_cylinders_modes_are_solved_once_and_read_only() -> None:
    """Cylinder.omega keeps each (m, n) mode per cylinder: the kept mode is the solved one,
    the same object on the next call, and its amplitudes cannot be changed by a caller."""
    cyl = Cylinder(0.031, 0.0028, 0.25, 70e9, 2700.0, 0.33)
    omega, amp = cyl.omega(2, 3)
    assert cyl.omega(2, 3)[1] is amp
    solved = cyl._solve(2, 3)
    assert omega == solved[0] and np.array_equal(amp, solved[1])
    assert not amp.flags.writeable
