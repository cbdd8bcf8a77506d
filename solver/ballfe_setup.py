"""Arrays the ball FE kernels need: reference geometry, material vector, starting state."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from . import ballfe_element as el
from .ball import Ball
from .ballmesh import BallMesh, ball_mesh, element_areas

if TYPE_CHECKING:
    from .ballfe import FEOptions


def material_vector(
    ball: Ball, mesh: BallMesh, bulk_linear: float, bulk_quadratic: float, jacobian_min: float
) -> np.ndarray:
    """The kernel's `par` (ballfe_element.P_*); density = ball mass / meshed volume."""
    par = np.zeros(el.N_PAR)
    par[el.P_K] = ball.K_Pa
    par[el.P_G0] = ball.G0_Pa
    par[el.P_GINF] = ball.Ginf_Pa
    par[el.P_BETA] = ball.beta_per_s
    par[el.P_RHO0] = ball.mass_kg / mesh.volume_m3()
    par[el.P_BULK_LIN] = bulk_linear
    # LS-DYNA's Q1 enters q squared: q = rho L (Q1^2 L tr(D)^2 - Q2 c tr(D)).
    par[el.P_BULK_QUAD] = bulk_quadratic**2
    par[el.P_JAC_MIN] = jacobian_min
    return par


def reference_data(
    nodes: np.ndarray,
    elements: np.ndarray,
    par: np.ndarray,
    hg_stiffness: float,
    hg_viscosity: float,
) -> np.ndarray:
    """(ne, N_REF) centre gradients, FB gamma vectors, radii, volumes, hourglass constants.

    Hourglass stiffness: hg_stiffness times the hourglass stiffness a fully integrated square
    of P-wave modulus M would have, 4/3 M per unit thickness, scaled by A b.b / 2 for shape
    and by the radius for the per-radian ring. Viscosity: hg_viscosity rho c A sqrt(b.b/2) r.
    """
    xe = nodes[elements]  # (ne, 4, 2)
    r, z = xe[..., 0], xe[..., 1]
    area = element_areas(nodes, elements)
    two_a = 2.0 * area
    b_r0 = (z[:, 1] - z[:, 3]) / two_a
    b_r1 = (z[:, 2] - z[:, 0]) / two_a
    b_z0 = (r[:, 3] - r[:, 1]) / two_a
    b_z1 = (r[:, 0] - r[:, 2]) / two_a
    h_r = r[:, 0] - r[:, 1] + r[:, 2] - r[:, 3]
    h_z = z[:, 0] - z[:, 1] + z[:, 2] - z[:, 3]
    radius = r.mean(axis=1)
    bb = 2.0 * (b_r0**2 + b_r1**2 + b_z0**2 + b_z1**2)
    modulus = par[el.P_K] + 4.0 / 3.0 * par[el.P_G0]
    rho = par[el.P_RHO0]
    ref = np.zeros((elements.shape[0], el.N_REF))
    ref[:, el.R_B0R0] = b_r0
    ref[:, el.R_B0R1] = b_r1
    ref[:, el.R_B0Z0] = b_z0
    ref[:, el.R_B0Z1] = b_z1
    ref[:, el.R_G0] = 0.25 * (1.0 - h_r * b_r0 - h_z * b_z0)
    ref[:, el.R_G1] = 0.25 * (-1.0 - h_r * b_r1 - h_z * b_z1)
    ref[:, el.R_RC] = radius
    ref[:, el.R_INV_RC] = 1.0 / radius
    ref[:, el.R_INV_2A] = 1.0 / two_a
    ref[:, el.R_VOL] = area * radius
    ref[:, el.R_AREA] = area
    ref[:, el.R_KHG] = hg_stiffness * 4.0 / 3.0 * modulus * 0.5 * area * bb * radius
    ref[:, el.R_CHG] = (
        hg_viscosity * rho * math.sqrt(modulus / rho) * area * np.sqrt(0.5 * bb) * radius
    )
    return ref


def mesh_at_rest(
    ball: Ball, level: str, opts: FEOptions
) -> tuple[BallMesh, np.ndarray, np.ndarray, np.ndarray]:
    """(mesh, par, node coordinates (m), ref) of the ball's mesh at rest, centred at the
    origin, with opts' material and hourglass knobs: what the studies of the mesh start from."""
    grid = ball_mesh(ball.radius_m, level)
    par = material_vector(ball, grid, opts.bulk_linear, opts.bulk_quadratic, opts.jacobian_min)
    x = np.array(grid.nodes)
    ref = reference_data(x, grid.elements, par, opts.hourglass_stiffness,
                         opts.hourglass_viscosity)
    return grid, par, x, ref


def fresh_state(n_elements: int) -> tuple[np.ndarray, np.ndarray]:
    """(cbar, hist) of an unstrained ball: Cbar = I, arm strain 0."""
    cbar = np.zeros((n_elements, 4))
    cbar[:, :3] = 1.0
    return cbar, np.zeros((n_elements, 4))


def stable_step(nodes: np.ndarray, elements: np.ndarray, ref: np.ndarray, par: np.ndarray,
                velocities: np.ndarray | None = None,
                state: tuple[np.ndarray, np.ndarray] | None = None) -> float:
    """Smallest element step (s) the time loop would take the limit from: of the ball at rest,
    or at nodes moving at velocities (nn, 2) (m/s) with element state (cbar, hist)."""
    nn = nodes.shape[0]
    cbar, hist = fresh_state(elements.shape[0]) if state is None else (
        state[0].copy(), state[1].copy())
    v = np.zeros((nn, 2)) if velocities is None else velocities
    _, dt, _ = el.element_forces(nodes, v, 0.0, elements, ref, cbar, hist, par,
                                 np.zeros((nn, 2)))
    return float(dt)


def critical_step(
    nodes: np.ndarray,
    elements: np.ndarray,
    ref: np.ndarray,
    par: np.ndarray,
    mass: np.ndarray,
    axis: np.ndarray,
    state: tuple[np.ndarray, np.ndarray] | None = None,
) -> float:
    """True critical step 2 / omega_max (s) of central differences on the ball at rest, or
    deformed to nodes with element state (cbar, hist) (ballfe.state_at).

    omega_max^2 is the largest eigenvalue of M^-1/2 K M^-1/2, K the kernel's own tangent
    by central differences of its forces (hourglass stiffness included; the Maxwell arms
    glassy, as over a step much shorter than their relaxation), M the lumped mass
    (kg/rad, (nn,)), r fixed on the axis nodes: what stable_step's element estimate
    L / c bounds from below. The contact springs are not in K (FEOptions budgets for them).
    """
    from scipy.sparse.linalg import LinearOperator, eigsh

    nn = nodes.shape[0]
    free = np.ones((nn, 2), dtype=bool)
    free[axis, 0] = False
    idx = np.flatnonzero(free.ravel())
    root_m = np.sqrt(np.repeat(mass, 2)[idx])
    # A 1e-9 relative displacement: the forces stay linear in it, and round-off in the
    # difference (1e-16 of forces of size K 1e-9) stays 1e-7 of it.
    h = 1e-9 * float(np.ptp(nodes))
    f = np.zeros((nn, 2))
    start = fresh_state(elements.shape[0]) if state is None else state

    def force(du: np.ndarray) -> np.ndarray:
        d = np.zeros(2 * nn)
        d[idx] = du
        # dt_prev = 0: the state stays where it is, the forces are its response to du alone
        el.element_forces(nodes + d.reshape(nn, 2), np.zeros((nn, 2)), 0.0, elements, ref,
                          start[0].copy(), start[1].copy(), par, f)
        return f.ravel()[idx].copy()

    def matvec(u: np.ndarray) -> np.ndarray:
        du = h * np.ravel(u) / root_m
        return -(force(du) - force(-du)) / (2.0 * h) / root_m

    op = LinearOperator((idx.size, idx.size), matvec=matvec, dtype=np.float64)
    lam = eigsh(op, k=1, which="LA", tol=1e-8, return_eigenvectors=False)[0]
    return 2.0 / math.sqrt(lam)
