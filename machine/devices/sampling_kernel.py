"""Numba kernel: a rig's sampled sensors over one plant chunk (signal, amplifier, sample clock).

machine.devices.sampled prepares the arrays; this does for every channel of every sampled
sensor what numpy and scipy did call by call (four or five small-array calls a channel a
chunk, each costing more than its arithmetic): the physical signal from the plant's trace,
the amplifier's biquad (filter_kernel.biquad), and the samples on the sensor's own clock
by linear interpolation with np.interp's arithmetic, so the samples are the same to the bit.
error_model="numpy" also divides as np.interp does (by zero to inf, no exception).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .filter_kernel import biquad

# chan[k]: where channel k's signal comes from, how it is scaled, and whose it is
SRC_DRIVE, SRC_PITCHER, SRC_CONSTANT = 0, 1, 2  # column * scale + offset; column / scale; value
CH_SOURCE, CH_COLUMN, CH_SCALE, CH_OFFSET, CH_SENSOR, CH_FILTERED, CH_NOISE, CH_INDEX = range(8)
N_CHAN = 8  # CH_NOISE: rms noise (units); CH_INDEX: the channel's place in its sensor
# state[k]: the biquad's two delays and the last filtered value (the previous sub-step's)
ST_Z0, ST_Z1, ST_Y = range(3)
N_STATE = 3
# clock[s]: each sensor's sample clock, the time of the sub-step before the chunk, its
# channels, where its noise stream stands, and this chunk's first sample time
CL_NEXT, CL_PERIOD, CL_T_PREV, CL_STARTED, CL_CHANNELS, CL_CURSOR, CL_FIRST = range(7)
N_CLOCK = 7


@njit(cache=True, error_model="numpy", inline="always")
def interp_at(x: float, xp: np.ndarray, fp: np.ndarray) -> float:
    """np.interp(x, xp, fp) for one x and increasing xp (numpy's branches and arithmetic)."""
    n = xp.shape[0]
    if x < xp[0]:
        return fp[0]
    if x >= xp[n - 1]:
        return fp[n - 1]
    j = 0
    while xp[j + 1] <= x:
        j += 1
    if xp[j] == x:
        return fp[j]
    slope = (fp[j + 1] - fp[j]) / (xp[j + 1] - xp[j])
    y = slope * (x - xp[j]) + fp[j]
    if np.isnan(y):
        y = slope * (x - xp[j + 1]) + fp[j + 1]
        if np.isnan(y) and fp[j] == fp[j + 1]:
            y = fp[j]
    return y


@njit(cache=True, error_model="numpy")
def sample_chunk(drive: np.ndarray, pitcher: np.ndarray, t: np.ndarray, t0: int,
                 chan: np.ndarray, values: np.ndarray, filt: np.ndarray, state: np.ndarray,
                 clock: np.ndarray, noise: np.ndarray, counts: np.ndarray,
                 out: np.ndarray, summary: np.ndarray) -> None:
    """Condition every channel over the chunk and take the samples that fall in it.

    drive (n, drive_kernel.N_TRACE), pitcher (n, pitcher_kernel.N_TRACE): the chunk's
    traces at the sub-step end times t (n,) int64 ns; t0: the chunk's start (ns).
    chan (C, N_CHAN): each channel's source, scale, sensor and whether it is filtered;
    values (C,): the SRC_CONSTANT channels' value for this chunk; filt (C, 3, 3): the
    biquad's b, a and its unit initial state (lfilter_zi) in row 2. state (C, N_STATE) and
    clock (S, N_CLOCK), updated: on a sensor's first chunk its delays start settled on the
    first value, which stands for the time t0 before it. counts (S,): the samples each
    sensor takes, at first + j period (ns), into out[k, :counts[s]]: interpolated between
    the last value before the chunk and the chunk's filtered trace, plus rms noise times
    the sensor's next standard normals from noise (S, L) (its generator's stream: for a
    sensor of C channels and m samples, the next C m of them, channel after channel, as
    one draw of shape (C, m) would give). The caller keeps C m of them ahead of the cursor.
    summary (2,) int64: the earliest next sample time and the furthest noise cursor, after.
    """
    n = t.shape[0]
    last = t[n - 1]
    for s in range(clock.shape[0]):
        nxt = clock[s, CL_NEXT]
        counts[s] = (last - nxt) // clock[s, CL_PERIOD] + 1 if nxt <= last else 0
        if counts[s] > out.shape[1]:
            raise ValueError("sample_chunk: more samples than out has room for")
    tt = np.empty(n + 1)
    for i in range(n):
        tt[i + 1] = t[i]
    x = np.empty(n)
    y = np.empty(n)
    yy = np.empty(n + 1)
    zi = np.empty(2)
    for k in range(chan.shape[0]):
        s = int(chan[k, CH_SENSOR])
        first = clock[s, CL_STARTED] == 0
        src = int(chan[k, CH_SOURCE])
        col = int(chan[k, CH_COLUMN])
        scale = chan[k, CH_SCALE]
        offset = chan[k, CH_OFFSET]
        for i in range(n):
            if src == SRC_DRIVE:
                x[i] = drive[i, col] * scale + offset
            elif src == SRC_PITCHER:
                x[i] = pitcher[i, col] / scale
            else:
                x[i] = values[k]
        if chan[k, CH_FILTERED] != 0.0:
            if first:  # the amplifier has settled on the first value
                state[k, ST_Z0] = filt[k, 2, 0] * x[0]
                state[k, ST_Z1] = filt[k, 2, 1] * x[0]
            zi[0], zi[1] = state[k, ST_Z0], state[k, ST_Z1]
            biquad(filt[k, 0], filt[k, 1], x, zi, y)
            state[k, ST_Z0], state[k, ST_Z1] = zi[0], zi[1]
        else:
            y[:] = x
        tt[0] = t0 if first else clock[s, CL_T_PREV]
        yy[0] = y[0] if first else state[k, ST_Y]
        yy[1:] = y
        nxt = clock[s, CL_NEXT]
        period = clock[s, CL_PERIOD]
        m = counts[s]
        rms = chan[k, CH_NOISE]
        at = clock[s, CL_CURSOR] + int(chan[k, CH_INDEX]) * m
        if at + m > noise.shape[1]:
            raise ValueError("sample_chunk: the noise stream ran out")
        for j in range(m):
            out[k, j] = interp_at(float(nxt + j * period), tt, yy) + rms * noise[s, at + j]
        state[k, ST_Y] = y[n - 1]
    summary[0] = clock[0, CL_NEXT] + counts[0] * clock[0, CL_PERIOD]
    summary[1] = 0
    for s in range(clock.shape[0]):
        m = counts[s]
        clock[s, CL_CURSOR] += clock[s, CL_CHANNELS] * m
        clock[s, CL_FIRST] = clock[s, CL_NEXT]
        clock[s, CL_NEXT] += m * clock[s, CL_PERIOD]
        clock[s, CL_T_PREV] = last
        clock[s, CL_STARTED] = 1
        summary[0] = min(summary[0], clock[s, CL_NEXT])
        summary[1] = max(summary[1], clock[s, CL_CURSOR])
