"""ISO 6358 flow: the choked value, continuity at b and at the laminar patch, direction."""

from __future__ import annotations

import math

import pytest

from machine.plant.iso6358 import RHO0, T0, flow, forward_flow, series
from machine.units import DM3_S_BAR

C = 2.0 * DM3_S_BAR
B = 0.3
LAM = 0.999


def test_choked_flow_worked_number() -> None:
    # C = 2 dm^3/(s bar), 7 bar abs, 20 degC, choked: C rho0 p1 = 2e-8 * 1.185 * 7e5
    assert forward_flow(C, B, LAM, 7e5, T0, 1e5) == pytest.approx(0.01659, rel=1e-3)
    # hotter air flows less mass: sqrt(T0 / T1)
    hot = forward_flow(C, B, LAM, 7e5, 2 * T0, 1e5)
    assert hot == pytest.approx(C * RHO0 * 7e5 / math.sqrt(2.0), rel=1e-12)


def test_continuous_at_critical_ratio_and_laminar_patch() -> None:
    p1 = 6e5
    for r in (B, LAM):
        lo = forward_flow(C, B, LAM, p1, T0, p1 * (r - 1e-9))
        hi = forward_flow(C, B, LAM, p1, T0, p1 * (r + 1e-9))
        assert lo == pytest.approx(hi, rel=1e-5)
    # subsonic: the elliptic law of ISO 6358 at p2/p1 = 0.65
    s = (0.65 - B) / (1 - B)
    assert forward_flow(C, B, LAM, p1, T0, 0.65 * p1) == pytest.approx(
        C * RHO0 * p1 * math.sqrt(1 - s * s), rel=1e-12)
    # laminar patch: linear in the drop, zero at equal pressures
    assert forward_flow(C, B, LAM, p1, T0, p1) == 0.0
    a = forward_flow(C, B, LAM, p1, T0, p1 * (1 - 2e-4))
    b = forward_flow(C, B, LAM, p1, T0, p1 * (1 - 4e-4))
    assert b == pytest.approx(2 * a, rel=1e-9)


def test_direction_and_series() -> None:
    f = flow(C, B, LAM, 5e5, T0, 2e5, T0)
    assert f > 0 and flow(C, B, LAM, 2e5, T0, 5e5, T0) == pytest.approx(-f)
    # two equal restrictions in series pass C / sqrt(2)
    assert series(C, C) == pytest.approx(C / math.sqrt(2))
    assert series(C, 0.0) == 0.0


def test_zero_times_flow_is_a_zero_signed_as_the_pressures() -> None:
    # drive_kernel.deriv takes the regulator's vent, zero at all but an over-pressure, as
    # vent * (0.0 if p1 >= p2 else -0.0) without computing the flow: the same bits only if
    # the flow is finite and signed + exactly when p1 >= p2 (both sides of and at equality)
    for p1, p2 in ((7e5, 1e5), (1e5, 7e5), (1e5, 1e5), (1.01325e5, 1.013251e5), (3e5, 0.0)):
        for zero in (0.0, -0.0):
            f = flow(C, B, LAM, p1, T0, p2, T0)
            want = zero * f
            got = zero * (0.0 if p1 >= p2 else -0.0)
            assert math.isfinite(f)
            assert math.copysign(1.0, got) == math.copysign(1.0, want) and got == want
