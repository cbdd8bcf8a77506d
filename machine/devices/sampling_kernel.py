"""Numba kernel: a rig's sampled sensors over one plant chunk (signal, amplifier, sample clock).

machine.devices.sampled prepares the arrays; this does for every channel of every sampled
sensor what numpy and scipy did call by call (four or five small-array calls a channel a
chunk, each costing more than its arithmetic): the physical signal from the plant's trace,
the amplifier's biquad (filter_kernel.biquad), and the samples on the sensor's own clock
by linear interpolation with np.interp's arithmetic, so the samples are the same to the bit.
error_model="numpy" also divides as np.interp does (by zero to inf, no exception).

It also makes the frames of the sensors whose frames are all samples (frame_samples): per
frame samples, clamped, flagged, counted and packed into the frame's word as
plc.packing's encoder packs them (np.rint rounds half to even, as Python's round() does):
in Python, a frame at a time, that was ~3 us a frame at ~3300 frames per simulated second.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from plc.packing import IDENTITY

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
# frame[s]: how a sensor's samples become frames here (FR_PER 0: not here, in Python): its
# first channel row, its Seq signal's plan row (-1: none) and modulus, the latency (ns), its
# slots; its state: samples held over to the next chunk, the next Seq, this chunk's frames
(FR_PER, FR_ROW0, FR_SEQ, FR_SEQ_MOD, FR_LATENCY, FR_SLOT0, FR_SLOTS, FR_HELD, FR_SEQ_NEXT,
 FR_FRAMES) = range(10)
N_FRAME = 10
# slots[i]: one sample of a frame: its channel's row, its place in the frame, the value
# signal's DBC range, and the plan rows of the value signal and of its saturation flag
SL_ROW, SL_SAMPLE, SL_LO, SL_HI, SL_VALUE, SL_SAT = range(6)
N_SLOT = 6
# flat[r]: one frame made here: its sensor, its word (int64 bits) and its ready time (ns)
FL_SENSOR, FL_WORD, FL_READY = range(3)
N_FLAT = 3
# report[RP_* S + s] (S sensors): sensor s's entry in each per-sensor block of sample_chunk's
# report: its samples this chunk, its frames made here, its next Seq after them and its first
# sample's time (ns); the report's last three entries follow the N_REPORT blocks
RP_SAMPLES, RP_FRAMES, RP_SEQ_NEXT, RP_FIRST = range(4)
N_REPORT = 4
# plan[p]: how a signal's value becomes its bits (plc.packing.SignalPlan; exact in float64)
PL_KIND, PL_SCALE, PL_OFFSET, PL_START, PL_MASK, PL_RAW_LO, PL_RAW_HI = range(7)
N_PLAN = 7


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
def pack_signal(plan: np.ndarray, p: int, value: float) -> tuple[int, bool]:
    """Signal p's bits of the frame word (int64, bit 63 the sign bit) for a physical value,
    and whether its raw value fits its bits (else the encoder raises OverflowError)."""
    if plan[p, PL_KIND] == IDENTITY:
        r = np.rint(value)
    else:
        r = np.rint((value - plan[p, PL_OFFSET]) / plan[p, PL_SCALE])
    if not plan[p, PL_RAW_LO] <= r <= plan[p, PL_RAW_HI]:  # NaN too
        return 0, False
    return (np.int64(r) & np.int64(plan[p, PL_MASK])) << np.int64(plan[p, PL_START]), True


@njit(cache=True, error_model="numpy")
def frame_samples(s: int, m: int, out: np.ndarray, clock: np.ndarray, frame: np.ndarray,
                  slots: np.ndarray, plan: np.ndarray, held: np.ndarray, words: np.ndarray,
                  ready: np.ndarray) -> int:
    """Sensor s's frames of its held samples and this chunk's m (out[k, :m], the first at
    clock[s, CL_NEXT]): 0, or 1 + the plan row of a raw value that did not fit.

    Every FR_PER samples make a frame, ready one latency after its newest sample: its word
    (int64 bits of the little-endian payload) into words[s, f], that time (ns) into
    ready[s, f], the count into frame[s, FR_FRAMES]. A slot's value outside its DBC range
    is clamped and flagged, NaN reads at the bottom of the range, flagged (codec.clamp);
    the Seq counts on, wrapping at its modulus (Codec.next_seq). The samples left over go
    to held (C, at least FR_PER - 1) for the next chunk.
    """
    per = frame[s, FR_PER]
    n_held = frame[s, FR_HELD]
    full = (n_held + m) // per
    seq_row = frame[s, FR_SEQ]
    s0 = frame[s, FR_SLOT0]
    for f in range(full):
        w = np.int64(0)
        if seq_row >= 0:
            bits, ok = pack_signal(plan, seq_row, float(frame[s, FR_SEQ_NEXT]))
            if not ok:
                return 1 + seq_row
            w |= bits
            mod = frame[s, FR_SEQ_MOD]
            frame[s, FR_SEQ_NEXT] = (frame[s, FR_SEQ_NEXT] + 1) % mod if mod else 0
        for i in range(s0, s0 + frame[s, FR_SLOTS]):
            k = int(slots[i, SL_ROW])
            q = f * per + int(slots[i, SL_SAMPLE])
            v = held[k, q] if q < n_held else out[k, q - n_held]
            lo, hi = slots[i, SL_LO], slots[i, SL_HI]
            flag = 1.0
            if v < lo:
                v = lo
            elif v > hi:
                v = hi
            elif v != v:  # NaN: a broken sensor reads at the bottom of its range
                v = lo
            else:
                flag = 0.0
            p = int(slots[i, SL_VALUE])
            bits, ok = pack_signal(plan, p, v)
            if not ok:
                return 1 + p
            p = int(slots[i, SL_SAT])
            flag_bits, ok = pack_signal(plan, p, flag)
            if not ok:
                return 1 + p
            w |= bits | flag_bits
        words[s, f] = w
        newest = (f + 1) * per - n_held - 1  # this chunk's sample the frame ends with
        ready[s, f] = clock[s, CL_NEXT] + newest * clock[s, CL_PERIOD] + frame[s, FR_LATENCY]
    frame[s, FR_FRAMES] = full
    k0 = frame[s, FR_ROW0]
    for q in range(full * per, n_held + m):  # from held only when no frame was made
        for k in range(k0, k0 + clock[s, CL_CHANNELS]):
            held[k, q - full * per] = held[k, q] if q < n_held else out[k, q - n_held]
    frame[s, FR_HELD] = n_held + m - full * per
    return 0


@njit(cache=True, error_model="numpy")
def sample_chunk(drive: np.ndarray, pitcher: np.ndarray, t: np.ndarray, t0: int,
                 chan: np.ndarray, values: np.ndarray, filt: np.ndarray, state: np.ndarray,
                 clock: np.ndarray, noise: np.ndarray, counts: np.ndarray,
                 out: np.ndarray, report: np.ndarray, frame: np.ndarray, slots: np.ndarray,
                 plan: np.ndarray, held: np.ndarray, words: np.ndarray,
                 ready: np.ndarray, flat: np.ndarray) -> int:
    """Condition every channel over the chunk, take the samples that fall in it and make
    the frames of the sensors framed here: 0, or frame_samples' error (the bank is then
    left half-way through the chunk: the caller fails).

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
    frame (S, N_FRAME) int64, slots (T, N_SLOT), plan (P, N_PLAN), held (C, >= FR_PER - 1),
    words and ready (S, >= out's width) int64: frame_samples', for each sensor with
    frame[s, FR_PER] > 0; their frames also go to flat (>= S x out's width, N_FLAT) int64,
    sensor after sensor, a row a frame (FL_SENSOR, FL_WORD, FL_READY).
    report (N_REPORT S + 3,) int64, what the caller reads back in one piece: each sensor's
    counts, frame[:, FR_FRAMES], frame[:, FR_SEQ_NEXT] and clock[:, CL_FIRST] after (a
    block of S each), then the earliest next sample time, the furthest noise cursor and
    the number of rows in flat.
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
    for s in range(clock.shape[0]):
        if frame[s, FR_PER] > 0:
            err = frame_samples(s, counts[s], out, clock, frame, slots, plan, held, words, ready)
            if err:
                return err
    n_s = clock.shape[0]
    earliest = clock[0, CL_NEXT] + counts[0] * clock[0, CL_PERIOD]
    furthest = 0
    rows = 0
    for s in range(n_s):
        m = counts[s]
        clock[s, CL_CURSOR] += clock[s, CL_CHANNELS] * m
        clock[s, CL_FIRST] = clock[s, CL_NEXT]
        clock[s, CL_NEXT] += m * clock[s, CL_PERIOD]
        clock[s, CL_T_PREV] = last
        clock[s, CL_STARTED] = 1
        earliest = min(earliest, clock[s, CL_NEXT])
        furthest = max(furthest, clock[s, CL_CURSOR])
        report[RP_SAMPLES * n_s + s] = m
        report[RP_FRAMES * n_s + s] = frame[s, FR_FRAMES]
        report[RP_SEQ_NEXT * n_s + s] = frame[s, FR_SEQ_NEXT]
        report[RP_FIRST * n_s + s] = clock[s, CL_FIRST]
        if frame[s, FR_PER] > 0:
            for f in range(frame[s, FR_FRAMES]):
                flat[rows, FL_SENSOR] = s
                flat[rows, FL_WORD] = words[s, f]
                flat[rows, FL_READY] = ready[s, f]
                rows += 1
    report[N_REPORT * n_s] = earliest
    report[N_REPORT * n_s + 1] = furthest
    report[N_REPORT * n_s + 2] = rows
    return 0
