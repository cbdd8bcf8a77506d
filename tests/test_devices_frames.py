"""Field devices seen only through their CAN frames: decode, saturate, repeat, time a shot."""

from __future__ import annotations

import math
from dataclasses import replace

import can
import numpy as np
import pytest

from machine.config.devices import AnalogSpec, SwitchSpec
from machine.config.machine import load_machine
from machine.config.pitch import RPM
from machine.devices.gates import plane_times
from machine.plant import drive_kernel as k
from machine.plant import pitcher_kernel as pk
from machine.rig.rig import Rig
from machine.session.calibrate import calibrate, plc_config
from plc import fieldbus
from plc.fieldbus import unwrap_us, wrap_us
from plc.packing import layout
from solver.bat import load_bat

DB = fieldbus.database()
BAT = load_bat("ash")
PRESSURE = 5e5
RPM_SET = 2000.0


def _unfiltered_ideal():
    m = load_machine().ideal()
    devs = tuple(replace(d, bandwidth_hz=0.0) if isinstance(d, AnalogSpec) else d
                 for d in m.devices)
    return m.with_devices(devs)


def cmd(name: str, **values: float) -> can.Message:
    msg = layout(name)  # sealed with the E2E profile's Crc
    return can.Message(arbitration_id=msg.frame_id, is_extended_id=False,
                       data=msg.encode(values))


def shot(rig: Rig, release_delay_ns: int | None, brake: bool = True, t_end: int = 400_000_000):
    """A scripted controller that sees only frames: fire, release the ball from the progress
    edge, brake at the brake-zone edge. Returns (frames, plant chunks)."""
    rig.handle(cmd("ValveCmd", Position=1, Mode=0, Seq=1, ActTime_us=wrap_us(20_000_000)))
    frames, chunks, released = [], [], False
    while rig.t_ns < t_end:
        chunks.append(rig.step_to(rig.t_ns + 1_000_000))
        for f in rig.poll():
            frames.append(f)
            if f.arbitration_id != DB.get_message_by_name("SwitchEdge").frame_id:
                continue
            d = DB.decode_message(f.arbitration_id, f.data, decode_choices=True)
            edge = unwrap_us(int(d["EdgeTime_us"]), rig.t_ns)
            if d["Channel"] == "progress" and d["Level"] and not released and release_delay_ns:
                rig.handle(cmd("FeedCmd", Release=1, Lock=0, Mode=0, Seq=2,
                               ActTime_us=wrap_us(edge + release_delay_ns)))
                released = True
            if d["Channel"] == "brake_zone" and d["Level"] and brake:
                rig.handle(cmd("BrakeCmd", Arm=1, Mode=1, Seq=3, ActTime_us=0))
    return frames, chunks


def _concat(chunks, part: str) -> tuple[np.ndarray, np.ndarray]:
    t = np.concatenate([getattr(c, part).t_ns for c in chunks]).astype(float)
    rows = np.concatenate([getattr(c, part).rows for c in chunks])
    return t, rows


def _by_name(frames: list[can.Message]) -> dict[str, list[can.Message]]:
    out: dict[str, list[can.Message]] = {}
    for f in frames:
        out.setdefault(DB.get_message_by_frame_id(f.arbitration_id).name, []).append(f)
    return out


@pytest.fixture(scope="module")
def ideal_shot():
    m = _unfiltered_ideal()
    rig = Rig(m, BAT, seed=3, pressure_pa_g=PRESSURE, rpm=(RPM_SET, RPM_SET), location_m=0.7)
    frames, chunks = shot(rig, 40_000_000)
    return m, rig, _by_name(frames), chunks


def _sample_times(msg: can.Message, spec: AnalogSpec, n: int, bitrate: int) -> np.ndarray:
    """Sample instants (ns) of a frame's n samples, from its timestamp."""
    ts = round(msg.timestamp * 1e9)
    frame_ns = round(fieldbus.frame_bits(len(msg.data), worst_case=False) * 1e9 / bitrate)
    last = ts - round(spec.latency_s * 1e9) - frame_ns
    period = round(1e9 / spec.sample_hz)
    return np.array([last - (n - 1 - i) * period for i in range(n)], float)


def _check_samples(frames, name, prefix, n, truth, spec, bitrate) -> int:
    """Decoded samples equal the physical value within half a step, unless flagged."""
    m = DB.get_message_by_name(name)
    checked = 0
    for f in frames[name]:
        d = m.decode(f.data, decode_choices=False)
        for i, t in enumerate(_sample_times(f, spec, n, bitrate)):
            sig = f"{prefix}{i}" if n > 1 else prefix
            step = m.get_signal_by_name(sig).scale
            sat = d[f"Sat{i}"] if n > 1 else 0
            if not sat:
                assert d[sig] == pytest.approx(truth(t), abs=0.5 * step + 1e-9), (name, t)
                checked += 1
    return checked


def test_sampled_frames_decode_to_physics(ideal_shot) -> None:
    m, rig, frames, chunks = ideal_shot
    t, d = _concat(chunks, "drive")
    tp, pw = _concat(chunks, "pitcher")
    br = m.bus.bitrate

    def spec(kind):
        return m.device(kind)

    n = _check_samples(frames, "TorqueSamples", "Torque", 4,
                       lambda x: np.interp(x, t, d[:, k.C_TCELL]), spec("torque_cell"), br)
    n += _check_samples(frames, "AngleSamples", "Angle", 4,
                        lambda x: math.degrees(np.interp(x, t, d[:, k.C_TH])),
                        spec("potentiometer"), br)
    assert n > 3500  # 0.4 s of two 5 kHz streams, less the frames still in flight
    press = DB.get_message_by_name("Pressures")
    for f in frames["Pressures"]:
        v = press.decode(f.data)
        (ts,) = _sample_times(f, spec("pressure"), 1, br)
        for sig, col in (("Cap", k.C_PA), ("Rod", k.C_PB), ("Supply", k.C_PR)):
            want = np.interp(ts, t, d[:, col]) / 1e5
            if v[f"{sig}Sat"]:  # the brake's cushion spike passes the 16 bar transducer
                assert v[f"{sig}_bar"] == 16.0 and want > 16.0
            else:
                assert v[f"{sig}_bar"] == pytest.approx(want, abs=0.0005 + 1e-9)
    tacho = DB.get_message_by_name("WheelSpeeds")
    for f in frames["WheelSpeeds"]:
        v = tacho.decode(f.data)
        (ts,) = _sample_times(f, spec("tachometer"), 1, br)
        assert v["Upper_rpm"] == pytest.approx(np.interp(ts, tp, pw[:, pk.T_W1]) / RPM, abs=0.05)
    reg = DB.get_message_by_name("RegulatorStatus")
    atm = m.drive.ambient_pa
    for f in frames["RegulatorStatus"]:
        (ts,) = _sample_times(f, spec("regulator"), 1, br)
        want = (np.interp(ts, t, d[:, k.C_PR]) - atm) / 1e5
        assert reg.decode(f.data)["Output_bar"] == pytest.approx(want, abs=0.0005 + 1e-9)
    pos = DB.get_message_by_name("PositionerStatus")
    assert {pos.decode(f.data)["Position_mm"] for f in frames["PositionerStatus"]} == {700.0}


def test_switch_edges_carry_the_crossing_time(ideal_shot) -> None:
    m, rig, frames, chunks = ideal_shot
    t, d = _concat(chunks, "drive")
    th = d[:, k.C_TH]
    msg = DB.get_message_by_name("SwitchEdge")
    rising = {}
    for f in frames["SwitchEdge"]:
        v = msg.decode(f.data)
        if v["Level"] and str(v["Channel"]) not in rising:
            rising[str(v["Channel"])] = unwrap_us(int(v["EdgeTime_us"]), round(f.timestamp * 1e9))
        # the frame follows its edge by the terminal's latency, never before it
        assert f.timestamp * 1e9 >= unwrap_us(int(v["EdgeTime_us"]), round(f.timestamp * 1e9))
    for ch in ("progress", "impact_zone", "brake_zone"):
        spec = m.device("proximity_switch", ch)
        assert isinstance(spec, SwitchSpec)
        i = int(np.argmax(th >= spec.start_rad))
        f = (spec.start_rad - th[i - 1]) / (th[i] - th[i - 1])
        cross = t[i - 1] + f * (t[i] - t[i - 1])
        # the stamp is the output edge (crossing + switching delay), to the microsecond
        assert rising[ch] == pytest.approx(cross + spec.delay_s * 1e9, abs=1000.0)


def test_gates_and_curtain_measure_the_pitch(ideal_shot) -> None:
    m, rig, frames, _ = ideal_shot
    (flight,) = [f for f in rig.plant.flights if f.kind == "pitch"]
    r = m.flight.radius_m
    gate = DB.get_message_by_name("GateEdge")
    edges = {}
    for f in frames["GateEdge"]:
        v = gate.decode(f.data)
        edges.setdefault((str(v["Channel"]), int(v["Level"])),
                         unwrap_us(int(v["EdgeTime_us"]), round(f.timestamp * 1e9)))
    for g in (d for d in m.devices if d.kind == "light_gate"):
        (t_block,) = plane_times(flight, g.distance_m + r)
        assert edges[(g.channel, 1)] == pytest.approx(t_block + g.response_s * 1e9, abs=1000.0)
    # ball speed in, as a PLC computes it from two gates 100 mm apart
    dt = (edges[("in_b", 1)] - edges[("in_a", 1)]) * 1e-9
    v_in = 0.100 / dt
    _, mid = flight.trajectory.crossing(0.5 * (1.100 + 1.000))
    assert v_in == pytest.approx(np.linalg.norm(mid[3:]), rel=1e-3)  # 1 us stamps over 2.7 ms
    cur = DB.get_message_by_name("CurtainCross")
    (c,) = frames["CurtainCross"]
    v = cur.decode(c.data)
    truth = rig.devices[[d.node for d in rig.devices].index("GATES")].crossings[0]
    pitch_mm = m.device("light_curtain").beam_pitch_m * 1e3
    assert v["Valid"] == 1
    assert v["Location_mm"] == pytest.approx(truth["true_location_mm"], abs=pitch_mm / 2 + 0.05)
    assert v["Height_mm"] == pytest.approx(truth["true_height_mm"], abs=pitch_mm / 2 + 0.5)


def test_status_frames_and_heartbeats(ideal_shot) -> None:
    m, rig, frames, chunks = ideal_shot
    t, d = _concat(chunks, "drive")
    valve = DB.get_message_by_name("ValveStatus")
    for f in frames["ValveStatus"]:
        v = valve.decode(f.data, decode_choices=False)
        # sampled one status latency and one frame time before the frame completes
        frame_ns = fieldbus.frame_bits(valve.length, worst_case=False) * 1000  # at 1 Mbit/s
        at = round(f.timestamp * 1e9) - 100_000 - frame_ns
        assert v["Spool"] == pytest.approx(np.interp(at, t, d[:, k.C_SPOOL]), abs=0.005 + 1e-9)
    nodes = {n.name for n in DB.nodes} - {"PLC", "HOST"}  # the machine's own field nodes
    for node in nodes:
        beats = frames[fieldbus.heartbeat_name(node)]
        states = [DB.decode_message(b.arbitration_id, b.data, decode_choices=False)["State"]
                  for b in beats]
        assert states[0] == fieldbus.NMT_BOOT_UP
        assert set(states[1:]) == {fieldbus.NMT_OPERATIONAL}
        assert len(beats) == pytest.approx(0.4 / m.bus.heartbeat_s, abs=1)


def test_timed_shot_ball_meets_bat_at_impact_angle() -> None:
    """The calibrated release delay, applied from the progress edge over CAN, brings the ball
    to the bat as the bat reaches the impact angle."""
    m = _unfiltered_ideal()
    cal = calibrate(m, BAT, (PRESSURE, PRESSURE + 5e4), (RPM_SET, RPM_SET + 100.0), 0.7)
    cfg = plc_config(cal, m, BAT)  # what the PLC reads: it knows nothing of the machine
    delay = cfg.release_delay_s(PRESSURE / 1e5, RPM_SET)
    assert delay > cfg.timing.command_lead_s
    rig = Rig(m, BAT, seed=1, pressure_pa_g=PRESSURE, rpm=(RPM_SET, RPM_SET), location_m=0.7)
    # the delay runs from the flag's crossing: one switching delay before the edge
    _, chunks = shot(rig, round((delay - cfg.sensing.switch_delay_s) * 1e9))
    t, d = _concat(chunks, "drive")
    i = int(np.argmax(d[:, k.C_TH] >= m.impact_rad))
    t_bat = np.interp(m.impact_rad, d[i - 1:i + 1, k.C_TH], t[i - 1:i + 1])
    (flight,) = rig.plant.flights
    t_ball, state = flight.trajectory.crossing(rig.plant.contact_y_m(0.7))
    # a 20 us grid for the commands and 1 us stamps; 0.1 ms is 0.3 deg of bat, 4 mm of ball
    assert t_ball == pytest.approx(t_bat, abs=1e5)
    assert (state[0] + BAT.pivot_m) == pytest.approx(0.7, abs=1e-9)


def test_saturation_is_clamped_and_flagged() -> None:
    m = _unfiltered_ideal()
    rig = Rig(m, BAT, seed=0, pressure_pa_g=8e5, rpm=(RPM_SET, RPM_SET), location_m=0.7)
    frames, _ = shot(rig, None, brake=False, t_end=300_000_000)
    frames = _by_name(frames)
    assert any(f.kind == "overtravel" for f in rig.plant.drive.faults)
    tm = DB.get_message_by_name("TorqueSamples")
    top = tm.get_signal_by_name("Torque0").maximum
    lo = tm.get_signal_by_name("Torque0").minimum
    flagged = 0
    for f in frames["TorqueSamples"]:
        v = tm.decode(f.data)
        for i in range(4):
            if v[f"Sat{i}"]:
                flagged += 1
                assert v[f"Torque{i}"] in (pytest.approx(top), pytest.approx(lo))
            else:
                assert lo < v[f"Torque{i}"] < top
    # The cell's range (+/-8.2 kN m) is sized for ball impacts, so the crash into the hard
    # stop stays inside it: no flag, and every value strictly inside the range (above).
    assert flagged == 0
    pm = DB.get_message_by_name("Pressures")
    rod = [pm.decode(f.data) for f in frames["Pressures"]]
    assert any(r["RodSat"] and r["Rod_bar"] == 16.0 for r in rod)  # cushion spike > 16 bar


def _frames(seed: int) -> list[tuple[float, int, bytes]]:
    rig = Rig(load_machine(), BAT, seed=seed, pressure_pa_g=PRESSURE, rpm=(RPM_SET, RPM_SET),
              location_m=0.7)
    frames, _ = shot(rig, 40_000_000, t_end=200_000_000)
    return [(f.timestamp, f.arbitration_id, bytes(f.data)) for f in frames]


def test_same_seed_same_frames() -> None:
    a, b, c = _frames(11), _frames(11), _frames(12)
    assert a == b
    assert a != c  # the noise is real: another seed gives other data
    assert len(a) > 500 and all(f[1] < 0x800 for f in a)  # 11-bit identifiers


def test_scheduled_command_acts_on_time_or_late_flagged() -> None:
    m = _unfiltered_ideal()
    rig = Rig(m, BAT, pressure_pa_g=PRESSURE)
    rig.step_to(10_000_000)
    rig.handle(cmd("ValveCmd", Position=1, Mode=0, Seq=7, ActTime_us=wrap_us(12_345_000)))
    rig.handle(cmd("ValveCmd", Position=2, Mode=0, Seq=8, ActTime_us=wrap_us(5_000_000)))
    rig.step_to(30_000_000)
    valve = rig.devices[[d.node for d in rig.devices].index("VALVE")]
    # the late one (5 ms, received at 10 ms) acts at once; the timed one at its time
    assert valve.executed[0] == (10_000_000, "retract", "valve")
    assert valve.executed[1] == (12_345_000, "extend", "valve")
    status = [DB.decode_message(f.arbitration_id, f.data, decode_choices=False)
              for f in rig.poll() if f.arbitration_id == 0x182]
    assert any(s["Late"] == 1 and s["LastSeq"] == 8 for s in status)
    assert any(s["Late"] == 0 and s["LastSeq"] == 7 and s["ActedTime_us"] == 12345
               for s in status)
    # a brake armed and cancelled never acts
    rig.handle(cmd("BrakeCmd", Arm=1, Mode=0, Seq=9, ActTime_us=wrap_us(50_000_000)))
    rig.handle(cmd("BrakeCmd", Arm=0, Mode=0, Seq=10, ActTime_us=0))
    rig.step_to(60_000_000)
    assert all(e[2] != "brake" for e in valve.executed)
    assert not rig.handle(cmd("Heartbeat_PLC", State=5))  # not a command any device takes


def test_impact_hook_shows_in_torque_cell_and_out_gates() -> None:
    """A session feeds an impact back: the cell sees the reaction, the gates the hit ball."""
    m = load_machine().ideal()  # with the amplifier's 2 kHz bandwidth this time
    cal = calibrate(m, BAT, (PRESSURE, PRESSURE + 5e4), (RPM_SET, RPM_SET + 100.0), 0.7)
    delay = plc_config(cal, m, BAT).release_delay_s(PRESSURE / 1e5, RPM_SET)
    rig = Rig(m, BAT, seed=2, pressure_pa_g=PRESSURE, rpm=(RPM_SET, RPM_SET), location_m=0.7)
    frames: list[can.Message] = []
    t_hit = None
    hit = False
    rig.handle(cmd("ValveCmd", Position=1, Mode=0, Seq=1, ActTime_us=wrap_us(20_000_000)))
    while rig.t_ns < 300_000_000:
        step = rig.t_ns + 1_000_000
        if t_hit is None and rig.plant.flights:
            t_ball, _ = rig.plant.flights[0].trajectory.crossing(rig.plant.contact_y_m(0.7))
            t_hit = (int(t_ball) // rig.plant.dt_ns) * rig.plant.dt_ns
        if t_hit is not None and not hit and t_hit <= step:
            # stop exactly at contact and hand the solver's answer back: a 1 ms half-sine
            # reaction of 6 kN m peak against the swing, and the ball out at 40 m/s
            hit = True
            rig.step_to(t_hit)
            frames += rig.poll()
            pulse = -6000.0 * np.sin(np.pi * (np.arange(50) + 0.5) / 50)
            rig.plant.apply_impact(t_hit, 20_000, pulse, np.array([0.0, 40.0, 0.0]))
        rig.step_to(step)
        for f in rig.poll():
            frames.append(f)
            if f.arbitration_id == 0x188:
                d = DB.decode_message(f.arbitration_id, f.data)
                edge = unwrap_us(int(d["EdgeTime_us"]), rig.t_ns)
                if d["Channel"] == "progress" and d["Level"] and not rig.plant.pitcher.exits:
                    rig.handle(cmd("FeedCmd", Release=1, Lock=0, Mode=0, Seq=2,
                                   ActTime_us=wrap_us(edge + round(delay * 1e9))))
    assert t_hit is not None
    by = _by_name(frames)
    tm = DB.get_message_by_name("TorqueSamples")
    period = round(1e9 / m.device("torque_cell").sample_hz)
    samples = []
    for f in by["TorqueSamples"]:
        ts = _sample_times(f, m.device("torque_cell"), 4, m.bus.bitrate)
        v = tm.decode(f.data)
        samples += [(t, v[f"Torque{i}"]) for i, t in enumerate(ts)]
    before = [v for t, v in samples if t_hit - 5 * period <= t < t_hit]
    after = [v for t, v in samples if t_hit <= t < t_hit + 3_000_000]
    # the bat slows by ~13 rad/s in 1 ms while the pinion side runs on: the cell twists back
    # by a few mrad, hundreds of N m against a drive torque of ~100 N m
    assert min(after) < np.mean(before) - 200.0
    gate = DB.get_message_by_name("GateEdge")
    blocked = {}
    for f in by["GateEdge"]:
        v = gate.decode(f.data)
        t = unwrap_us(int(v["EdgeTime_us"]), round(f.timestamp * 1e9))
        if v["Level"] and t > t_hit:
            blocked.setdefault(str(v["Channel"]), t)
    assert blocked["out_b"] < blocked["out_a"]  # the hit ball goes back toward the pitcher
    v_out = 0.100 / ((blocked["out_a"] - blocked["out_b"]) * 1e-9)
    assert v_out == pytest.approx(40.0, rel=0.01)  # drag over the first metre: ~0.6 %
    assert len(by["CurtainCross"]) == 2  # pitched and hit ball both cross the curtain


def test_estop_centres_valve_and_stops_wheels() -> None:
    m = _unfiltered_ideal()
    rig = Rig(m, BAT, pressure_pa_g=PRESSURE, rpm=(RPM_SET, RPM_SET))
    rig.handle(cmd("ValveCmd", Position=1, Mode=1, Seq=1, ActTime_us=0))
    rig.step_to(60_000_000)
    rig.plant.set_safety(estop_ok=False)
    rig.handle(cmd("ValveCmd", Position=1, Mode=1, Seq=2, ActTime_us=0))  # ignored: no power
    rig.handle(cmd("FeedCmd", Release=1, Lock=0, Mode=1, Seq=3, ActTime_us=0))
    frames = _by_name(rig.run(600_000_000))
    valve = rig.devices[[d.node for d in rig.devices].index("VALVE")]
    assert [e[2] for e in valve.executed] == ["valve"]  # only the command before the e-stop
    assert rig.plant.drive.target == 0.0 and abs(rig.plant.drive.spool) < 1e-12
    assert not rig.plant.pitcher.exits  # no ball was fed
    assert max(rig.plant.pitcher.rpm) < RPM_SET - 5.0  # coasting down, no torque
    safety = [DB.decode_message(f.arbitration_id, f.data) for f in frames["SafetyState"]]
    changed = [s for s in safety if s["EStopOk"] == 0]
    assert changed and changed[0]["ChangeTime_us"] == 60_000
    feed = [DB.decode_message(f.arbitration_id, f.data) for f in frames["FeedStatus"]]
    assert feed[-1]["Locked"] == 1


def test_biquad_kernel_is_lfilter() -> None:
    # The amplifiers' filter kernel must be scipy's recursion, state included, to round-off.
    from scipy.signal import butter, lfilter, lfilter_zi

    from machine.devices.filter_kernel import biquad

    b, a = butter(2, 0.1)
    x = np.random.default_rng(0).standard_normal(64)
    zi = lfilter_zi(b, a) * x[0]
    y_ref, z_ref = lfilter(b, a, x, zi=zi.copy())
    y, z = np.empty_like(x), zi.copy()
    biquad(b, a, x, z, y)
    assert np.allclose(y, y_ref, atol=1e-12) and np.allclose(z, z_ref, atol=1e-12)


def test_one_point_interp_is_numpys_on_the_valves_trace() -> None:
    # The valve's status reads the spool at its sample time with sampling_kernel.interp_at
    # on the drive trace as it comes (int64 sub-step times, a strided column): np.interp's
    # numbers to the bit, times of a long session too (every time below 2**53 ns is exact
    # in float64, as np.interp converts them)
    from machine.devices.sampling_kernel import interp_at

    rng = np.random.default_rng(0)
    rows = rng.standard_normal((50, k.N_TRACE))
    for start in (0, 10**12, 3 * 10**15):
        t = start + 20_000 * np.arange(1, 51, dtype=np.int64)
        xs = rng.integers(t[0] - 30_000, t[-1] + 30_000, 500).tolist() + t.tolist()
        for x in xs:
            assert interp_at(float(x), t, rows[:, k.C_SPOOL]) == float(
                np.interp(x, t, rows[:, k.C_SPOOL]))
