"""Figures of the emulated machine: calibration, the 31 m/s power, bus load, speed of the rig."""

from __future__ import annotations

import math
import time

from machine.config.machine import load_machine
from machine.rig.rig import Rig
from machine.session.calibrate import calibrate, pressure_for_speed
from solver.bat import load_bat


def main() -> None:
    m = load_machine()
    for name in ("ash", "reinforced", "aluminum"):
        bat = load_bat(name)
        t0 = time.perf_counter()
        cal = calibrate(m, bat)
        dt = time.perf_counter() - t0
        v = [s.swing_speed_mps for s in cal.swings]
        print(f"{name:10s} swing {v[0]:.1f}..{v[-1]:.1f} m/s over "
              f"{cal.swings[0].pressure_pa_g / 1e5:g}..{cal.swings[-1].pressure_pa_g / 1e5:g} bar; "
              f"stops at <= {max(math.degrees(s.stop_rad) for s in cal.swings):.1f} deg; "
              f"release margin {cal.release_margin_s * 1e3:.1f} ms; calibrated in {dt:.2f} s")
    for speed in (13.0, 22.0, 31.0):
        s = pressure_for_speed(m, load_bat("aluminum"), speed)
        pw = s.power
        print(f"aluminum {speed:4.1f} m/s at {s.pressure_pa_g / 1e5:.3f} bar: valve->impact "
              f"{s.time_to_impact_s * 1e3:.1f} ms, mean {pw.mean_bat_w:.0f} W, peak "
              f"{pw.peak_bat_w:.0f} W, constant-power equivalent {pw.constant_power_w:.0f} W "
              f"(paper at 31 m/s: 3200 W)")
    rig = Rig(m, load_bat("ash"), pressure_pa_g=5e5, rpm=(2000.0, 2000.0))
    print(f"bus load {rig.load.load:.1%} at {m.bus.bitrate / 1e6:g} Mbit/s (worst-case stuffing)")
    t0 = time.perf_counter()
    frames = rig.run(1_000_000_000)
    dt = time.perf_counter() - t0
    print(f"rig: 1 s of machine time in {dt:.2f} s wall ({len(frames)} frames, 1 ms steps)")


if __name__ == "__main__":
    main()
