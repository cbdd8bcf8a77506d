"""The switch terminal's quiet box: a chunk it lets pass without a look brings no edge."""

from __future__ import annotations

import numpy as np

from machine.config.machine import load_machine
from machine.devices.switches import SwitchTerminal
from machine.rig.rig import Rig
from solver.bat import load_bat


def _near(term: SwitchTerminal, lo: float, hi: float) -> list[str]:
    """The switches SwitchTerminal._observe looks at for a chunk of angles lo..hi (rad)."""
    return [ch for _, ch, on_lo, on_hi, off_lo, off_hi in term._bounds
            if ((lo < off_lo or hi > off_hi) if term.level[ch]
                else (hi >= on_lo and lo <= on_hi))]


def test_the_quiet_box_never_hides_an_edge() -> None:
    rig = Rig(load_machine(), load_bat("ash"), 0)
    term = next(d for d in rig.devices if isinstance(d, SwitchTerminal))
    rng = np.random.default_rng(3)
    edges = sorted({b for row in term._bounds for b in row[2:]})
    span = (edges[0] - 0.2, edges[-1] + 0.2)
    passed = 0
    for _ in range(3000):
        # the bat anywhere (on an edge too), each switch at its level there or, now and
        # then, the other (within the hysteresis, or a level the bat left behind)
        th = float(rng.choice(edges)) if rng.random() < 0.2 else float(rng.uniform(*span))
        for _, ch, on_lo, on_hi, _, _ in term._bounds:
            term.level[ch] = (on_lo <= th <= on_hi) != (rng.random() < 0.15)
        ge, gt, le, lt = term._quiet_box(th)
        lo = th - float(rng.exponential(0.05))
        hi = th + float(rng.exponential(0.05))
        if lo >= ge and lo > gt and hi <= le and hi < lt:
            passed += 1
            assert _near(term, lo, hi) == []
    assert passed > 300  # the box lets most small chunks pass: it is tested, not empty
