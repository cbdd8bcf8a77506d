"""Tables 1 and 5 built: the static results (mass, CG, MOI about the pivot, COP; three-point bend),
as studies in the same format as the figures. Tolerances are the foundation issue's: mass 1 %,
CG 5 mm, MOI 1 %, COP 5 mm, bend 1 % of the paper's prediction.
"""

from __future__ import annotations

import functools
from typing import Any

import numpy as np

from solver.bat import load_bat
from solver.summary import bend_summary, paper_values

from . import plots
from .common import pct, signed
from .output import Check, StudyOutput

TABLE1_BATS = ("ash", "reinforced", "aluminum")
TABLE5_BATS = ("ash", "reinforced-braided", "aluminum")
# quantity -> (paper key, unit, tolerance, relative?, words)
TABLE1_QUANTITIES = {
    "mass_g": ("mass_g", "g", 0.01, True, "mass"),
    "cg_mm": ("cg_mm", "mm", 5.0, False, "CG"),
    "moi_pivot_kgm2": ("moi_kgm2", "kg m²", 0.01, True, "MOI about the pivot"),
}


def _judge(got: float, ref: float, tol: float, relative: bool) -> tuple[str, bool]:
    if relative:
        return pct(100 * (got / ref - 1), 2), abs(got / ref - 1) <= tol
    return signed(got - ref, "", 1), abs(got - ref) <= tol


def table1() -> StudyOutput:
    """Table 1 and the COP, batrig against the paper."""
    from solver.inertia import mass_properties

    paper = paper_values()
    rows, checks = [], []
    for n in TABLE1_BATS:
        mp = mass_properties(load_bat(n))
        got = {"mass_g": mp.mass_kg * 1e3, "cg_mm": mp.cg_m * 1e3,
               "moi_pivot_kgm2": mp.moi_pivot_kgm2, "cop_mm": mp.cop_m * 1e3}
        for q, (key, unit, tol, rel, words) in TABLE1_QUANTITIES.items():
            ref = paper["table1"][n][key]
            diff, ok = _judge(got[q], ref, tol, rel)
            rows.append({"bat": n, "quantity": q, "paper": ref, "batrig": got[q], "unit": unit})
            limit = f"{tol * 100:g} %" if rel else f"{tol:g} {unit}"
            checks.append(Check(f"{n}: {words} (within {limit})", f"{ref:g} {unit}",
                                f"{got[q]:.4g} {unit}", diff if rel else f"{diff} {unit}", ok))
        rows.append({"bat": n, "quantity": "cop_mm", "paper": paper["cop"].get(n, {}).get(
            "cop_mm"), "batrig": got["cop_mm"], "unit": "mm"})
    cop = paper["cop"]["ash"]["cop_mm"]
    got_cop = next(r["batrig"] for r in rows if r["bat"] == "ash" and r["quantity"] == "cop_mm")
    checks.append(Check("ash: pendulum COP of Eq 8 (within 5 mm)", f"{cop:g} mm",
                        f"{got_cop:.1f} mm", f"{got_cop - cop:+.1f} mm", abs(got_cop - cop) <= 5))
    return StudyOutput(
        name="table1", title="Table 1: bat mass, CG and MOI about the 75 mm pivot; COP (Eq 8)",
        conditions={"pivot_mm": 75.0, "bats": list(TABLE1_BATS)}, rows=rows,
        derived={r["bat"] + "." + r["quantity"]: r["batrig"] for r in rows},
        checks=checks,
        notes=["Ash and aluminum were fitted to Table 1 (tools/fit_profiles.py); 'reinforced' is "
               "ash plus the sleeve, so its row is a prediction.", _ash_f1_note()],
        figure=functools.partial(_bars, rows, "Table 1: batrig against the paper"),
    )


USUAL_WOOD_F1_HZ = 170.0  # "usually around 170 Hz" (D. A. Russell, Vibrational Modes of a
# Baseball Bat, Kettering University, 2003; docs/models.md)


def _ash_f1_note() -> str:
    """The ash bat's free-free f1 against the usual wood bat's, over the profiles Tables 1 and 5
    allow (solver/woodprofile.py's scan), with what it would take."""
    from solver.woodprofile import PRINTED_PRECISION, REPORT_SHAPES, f1_scan, free_free_f1

    f1 = free_free_f1(load_bat("ash"))
    ratio = (USUAL_WOOD_F1_HZ / f1) ** 2
    scan = f1_scan(REPORT_SHAPES)
    lo, hi = scan.range_hz()
    plo, phi = scan.range_hz(PRINTED_PRECISION)
    unfit = f"; {len(scan.rejected)} had no fit in the family" if scan.rejected else ""
    return (f"Where the paper's data and its physics disagree: the ash bat fitted to Table 1 and "
            f"Table 5 at the paper's 640 kg/m^3 has a free-free first bending mode of "
            f"{f1:.0f} Hz, against the ~{USUAL_WOOD_F1_HZ:.0f} Hz usual for wood bats "
            f"({100 * (f1 / USUAL_WOOD_F1_HZ - 1):+.0f} %). Table 1 fixes the mass "
            "distribution and Table 5 the bending stiffness, and the paper gives no profile: "
            f"over {len(REPORT_SHAPES)} taper and handle shapes (smoothstep or straight taper, "
            "its diameter rising early, evenly or late; straight or 12 % rising handle), each "
            f"solved for the same four figures ({len(scan.profiles)} fitted{unfit}), f1 is "
            f"{lo:.0f}-{hi:.0f} Hz, and {plo:.0f}-{phi:.0f} Hz with the targets anywhere within "
            "the tables' printed digits (845 g, 580 mm, 0.255 kg m^2, 2.51 mm, half a unit of "
            "the last digit; to first order, which exact refits confirm: "
            "bench/bench_ash_profiles.py). On the catalogue profile "
            f"{USUAL_WOOD_F1_HZ:.0f} Hz needs E1/rho {ratio:.2f} times Table 2's (13.9 GPa at "
            "640 kg/m^3), i.e. a stiffer or lighter wood than the paper's.")


def table5() -> StudyOutput:
    """Table 5, batrig against the paper's predictions."""
    paper = paper_values()["table5"]
    rows, checks = [], []
    for n in TABLE5_BATS:
        r = bend_summary(load_bat(n))
        ref = paper[n]
        rows.append({"bat": n, "quantity": "continuous_mm", "paper": ref["continuous_mm"],
                     "batrig": r["displacement_mm"], "experiment": ref["experiment_mm"],
                     "unit": "mm"})
        if "discrete_mm" in ref and "displacement_discrete_mm" in r:
            rows.append({"bat": n, "quantity": "discrete_mm", "paper": ref["discrete_mm"],
                         "batrig": r["displacement_discrete_mm"],
                         "experiment": ref["experiment_mm"], "unit": "mm"})
    for row in rows:
        diff, ok = _judge(row["batrig"], row["paper"], 0.01, True)
        checks.append(Check(f"{row['bat']}: {row['quantity'].split('_')[0]} prediction "
                            f"(within 1 %; experiment {row['experiment']:g} mm)",
                            f"{row['paper']:.2f} mm", f"{row['batrig']:.3f} mm", diff, ok))
    notes = []
    braided = [c for c in checks if c.what.startswith("reinforced-braided") and not c.reproduced]
    if braided:
        notes.append("Not reproduced: Table 4's braided sleeve (0.28 mm, ±45°) stiffens the "
                     "model's ash bat less than the paper's (solver/data/bats/"
                     "reinforced-braided.toml says why; "
                     "tests/test_solver_table5.py holds the figure).")
    return StudyOutput(
        name="table5", title="Table 5: three-point bend, 70 kgf at 430 mm, supports 150/710 mm",
        conditions={"load_N": 686.5, "supports_mm": [150.0, 710.0], "bats": list(TABLE5_BATS)},
        rows=rows, derived={r["bat"] + "." + r["quantity"]: r["batrig"] for r in rows},
        checks=checks, notes=notes, figure=functools.partial(_bend_bars, rows),
    )


def _bars(rows: list[dict[str, Any]], title: str):
    fig, (ax,) = plots.new_figure(1, height=3.8)
    judged = [r for r in rows if r["paper"] is not None]
    labels = [f"{r['bat']}\n{r['quantity'].split('_')[0]}" for r in judged]
    dev = [100 * (r["batrig"] / r["paper"] - 1) for r in judged]
    ax.bar(np.arange(len(dev)), dev, color=[plots.colour(r["bat"]) for r in judged])
    ax.axhline(0.0, color="k", linewidth=0.8)
    ax.axhspan(-1.0, 1.0, color="grey", alpha=0.15, label="±1 %")
    ax.set_xticks(np.arange(len(dev)), labels, fontsize="x-small")
    ax.set_ylabel("batrig vs paper (%)")
    ax.set_title(title)
    ax.legend()
    return fig


def _bend_bars(rows: list[dict[str, Any]]):
    fig, (ax,) = plots.new_figure(1, height=3.8)
    i = np.arange(len(rows))
    ax.bar(i - 0.27, [r["experiment"] for r in rows], 0.27, color="#bbbbbb",
           label="paper: experiment")
    ax.bar(i, [r["paper"] for r in rows], 0.27, color="#7f7f7f", label="paper: predicted")
    ax.bar(i + 0.27, [r["batrig"] for r in rows], 0.27, color="#1f77b4", label="batrig")
    ax.set_xticks(i, [f"{r['bat']}\n{r['quantity'].split('_')[0]}" for r in rows],
                  fontsize="small")
    ax.set_ylabel("centre displacement (mm)")
    ax.set_title("Table 5: three-point bend")
    fig.legend(loc="outside lower center", ncols=3, fontsize="small")
    return fig
