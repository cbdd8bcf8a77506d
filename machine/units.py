"""Conversion factors the machine's modules share; every quantity inside is SI, ns for time.

A factor multiplies a value in the named unit to give SI: `2.5 * BAR` is 2.5e5 Pa,
`3000 * RPM` is rad/s. MPH_PER_MPS goes the other way, for showing speeds in mph.
"""

from __future__ import annotations

import math

BAR = 1e5  # Pa per bar
DM3_S_BAR = 1e-8  # m^3/(s Pa) per dm^3/(s bar), ISO 6358's sonic conductance unit
RPM = 2.0 * math.pi / 60.0  # rad/s per rpm
MPS_PER_MPH = 0.44704  # m/s per mph, exact by the definition of the international mile
MPH_PER_MPS = 1.0 / MPS_PER_MPH
NS_PER_S = 1_000_000_000
NS_PER_MS = 1_000_000
