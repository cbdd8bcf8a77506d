"""Fitting G0 and beta to a load-cell curve (Fig 2), and reading the curve's CSV."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from solver.ball import load_ball
from solver.errors import ModelError
from solver.fitball import fit_ball, read_load_curve
from solver.wall import wall_impact

SYNTHETIC = load_ball("synthetic")


def write_curve(
    path: Path, t: np.ndarray, f: np.ndarray, header: str | None = "time_s,force_N"
) -> Path:
    lines = [header] if header else []
    lines += [f"{a:.9e},{b:.6e}" for a, b in zip(t, f, strict=True)]
    path.write_text("\n".join(lines) + "\n")
    return path


def test_round_trip_recovers_g0_and_beta(tmp_path: Path) -> None:
    # Fig 2's set-up: synthetic ball at 49 m/s on the load cell. Sample the FE curve at
    # 500 kHz (a piezo load cell's rate), add Gaussian noise of 2 % of the peak (seeded),
    # start the clock 0.3 ms early, and fit from G0 x1.5, beta x0.6. beta is the weakly seen
    # one: +3 % in beta moves the clean curve by only 18 N rms, so 1000 samples of 270 N noise
    # leave it ~1.5 % uncertain (G0 ~0.2 %); over six seeds the fit stayed within 3.3 % and
    # 0.2 %. Without noise it returns both to 0.05 %. 5 % is the requirement.
    truth = wall_impact(SYNTHETIC, 49.0)
    t = np.arange(0.0, truth.t_s[-1], 2e-6)
    f = np.interp(t, truth.t_s, truth.force_N)
    noisy = f + np.random.default_rng(2001).normal(0.0, 0.02 * f.max(), t.size)
    path = write_curve(tmp_path / "fig2.csv", t + 0.3e-3, noisy)
    start = (1.5 * SYNTHETIC.G0_Pa, 0.6 * SYNTHETIC.beta_per_s)
    fit = fit_ball(path, SYNTHETIC, 49.0, initial=start)
    assert fit.G0_Pa == pytest.approx(SYNTHETIC.G0_Pa, rel=0.05)
    assert fit.beta_per_s == pytest.approx(SYNTHETIC.beta_per_s, rel=0.05)
    assert fit.time_shift_s == pytest.approx(0.3e-3, abs=5e-6)
    # At the optimum what is left is the noise itself (within its sampling scatter).
    assert fit.rms_error_N == pytest.approx(0.02 * f.max(), rel=0.1)
    assert fit.ball.Ginf_Pa == SYNTHETIC.Ginf_Pa and fit.ball.K_Pa == SYNTHETIC.K_Pa


def test_csv_with_and_without_header(tmp_path: Path) -> None:
    t = np.linspace(0, 1e-3, 11)
    f = np.sin(np.pi * t / 1e-3) * 1e3
    for name, header, order in (("a.csv", "time_s,force_N", (t, f)), ("b.csv", None, (t, f))):
        got = read_load_curve(write_curve(tmp_path / name, *order, header=header))
        assert np.allclose(got[0], t) and np.allclose(got[1], f)
    reversed_cols = tmp_path / "c.csv"
    reversed_cols.write_text(
        "# load cell, 100 kHz\nforce_N, time_s\n"
        + "\n".join(f"{b},{a}" for a, b in zip(t, f, strict=True))
    )
    got = read_load_curve(reversed_cols)
    assert np.allclose(got[0], t) and np.allclose(got[1], f)


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("", "0 data rows"),
        ("time_s,force_N\n", "0 data rows"),
        ("time_ms,force_N\n0,1\n", "header .* must name columns"),
        ("0,1\n1,2\n2,x\n3,4\n4,5\n5,6\n", "line 3: expected two numbers"),
        ("0,1,2\n", "line 1: expected two numbers"),
        ("0,1\n1,2\n1,3\n3,4\n4,5\n", "must increase strictly"),
        ("0,0\n1,0\n2,-1\n3,0\n4,0\n", "never rises above 0"),
        ("0,1\n1,nan\n2,1\n3,1\n4,1\n", "non-finite"),
    ],
)
def test_corrupt_csv_is_one_model_error(tmp_path: Path, text: str, match: str) -> None:
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(ModelError, match=match) as info:
        read_load_curve(path)
    assert "\n" not in str(info.value)


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(ModelError, match="cannot read"):
        read_load_curve(tmp_path / "nope.csv")
