"""An emulated session end to end: its MCAP log read back, physics through the machine,
determinism, an interrupted session, and bad input."""

from __future__ import annotations

import math
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from machine.config.machine import load_machine
from machine.log import topics as lt
from machine.log.read import iter_messages, iter_timed_frames, log_info
from machine.plant import drive_kernel as k
from machine.session.calibrate import calibrate, plc_config
from machine.session.recorder import open_session_log
from machine.session.session import Session, ShotPlan
from plc.fieldbus import database
from solver.ball import load_ball
from solver.bat import load_bat

from .cli_helpers import assert_user_error, run
from .log_helpers import START_NS, wait_for_a_logged_shot

BAT = load_bat("ash")
BALL = load_ball("traditional")
DB = database()
EXPECTED_STATES = ["IDLE -> STARTING", "STARTING -> READY", "READY -> FIRE", "FIRE -> SWING",
                   "SWING -> BRAKE", "BRAKE -> RETURN", "RETURN -> COMPLETE",
                   "COMPLETE -> IDLE"]


def run_session(log_dir: Path, seed: int = 0, locations=(650.0, 700.0), traces=None):
    machine = load_machine()
    cfg = plc_config(calibrate(machine, BAT), machine, BAT)
    meta = {"bat": "ash", "ball": "traditional", "machine": "default", "seed": str(seed)}
    rec = open_session_log(log_dir, meta, BAT, BALL, machine, cfg, start_ns=START_NS)
    outcomes = []
    with rec, Session(machine, BAT, BALL, cfg, seed=seed, on_frame=rec.can_frame) as s:
        rec.attach_session(s)
        if traces is not None:
            step = s.rig.step_to

            def keep(t):
                chunk = step(t)
                traces.append((chunk.drive.t_ns.copy(), chunk.drive.col(k.C_TH).copy()))
                return chunk

            s.rig.step_to = keep
        for i, loc in enumerate(locations):
            o = s.shot(i + 1, ShotPlan(loc, 22.0, 27.0))
            rec.shot(s, o)
            outcomes.append(o)
    return rec.path, outcomes, cfg, machine


@pytest.fixture(scope="module")
def session(tmp_path_factory):
    traces: list = []
    path, outcomes, cfg, machine = run_session(tmp_path_factory.mktemp("log"), traces=traces)
    t = np.concatenate([a for a, _ in traces])
    th = np.concatenate([b for _, b in traces])
    return path, outcomes, cfg, machine, (t, th)


def test_every_frame_decodes_and_states_follow_the_sequence(session) -> None:
    path, outcomes, *_ = session
    n = 0
    for _, msg in iter_timed_frames(path):
        DB.get_message_by_frame_id(msg.arbitration_id).decode(bytes(msg.data))
        n += 1
    assert n > 40_000
    info = log_info(path)
    assert info["complete"] and info["shots"] == len(outcomes)
    for o in outcomes:
        assert o.as_dict()["valid"], o.as_dict()
        assert [s.split(":")[0] for s in o.states] == EXPECTED_STATES


def test_logged_angle_matches_the_plant(session) -> None:
    # Each AngleSamples frame's newest sample is the bat angle one sensor latency (0.2 ms)
    # and one frame time before the frame's timestamp, through a 1 kHz amplifier. Its error:
    # the filter's lag (~0.2 ms at up to ~2500 deg/s -> 0.5 deg), noise (3 x 0.02 deg) and a
    # quantum (0.025 deg): 0.6 deg. At rest the lag term vanishes: 0.1 deg.
    path, _, _, _, (t, th) = session
    errs, rest = [], []
    for _, t_ns, body in iter_messages(path, ["/can/AngleSamples"]):
        at = t_ns - 200_000 - 130_000
        truth = math.degrees(float(np.interp(at, t, th)))
        err = abs(body["Angle3"] - truth)
        errs.append(err)
        speed = abs(np.interp(at + 1e6, t, th) - np.interp(at - 1e6, t, th)) / 2e-3
        if speed < 1e-3:
            rest.append(err)
    assert max(errs) < 0.6 and max(rest) < 0.1 and len(rest) > 100


def test_hit_speed_through_the_machine_matches_the_solver(session) -> None:
    # The light gates time the hit ball 0.8-0.9 m from the bat; drag (dv/ds = -k v) slowed it
    # by exp(-k s) on the way. Corrected back to the bat, the machine's hit speed agrees with
    # the solver's within the gates' resolution (1 us stamps and 5 us jitter over ~3 ms:
    # 0.2 %), plus the hit ball's small angle to the gates' normal: 0.5 %.
    _, outcomes, cfg, machine, _ = session
    k_drag = machine.flight.drag_k
    for o in outcomes:
        d = o.as_dict()
        r_bat = cfg.sensing.bat_radius_mm(d["true_location_mm"]) * 1e-3
        s = 0.85 - r_bat - machine.flight.radius_m
        corrected = d["hit_speed_mps"] * math.exp(k_drag * s)
        assert corrected == pytest.approx(d["true_hit_speed_mps"], rel=0.005)


def test_switch_swing_speed_matches_the_potentiometer(session) -> None:
    # The PLC's swing speed is the impact-zone flag's 16.5 deg over the time between its
    # edges; the potentiometer's mean speed over the same sector agrees within 1 %
    # (its filter delays both crossings alike; 0.025 deg quanta on 16.5 deg).
    path, outcomes, cfg, *_ = session
    samples = [(t_ns, b["Angle3"]) for _, t_ns, b in iter_messages(path, ["/can/AngleSamples"])]
    ts = np.array([s[0] for s in samples], float)
    ang = np.array([s[1] for s in samples])
    lo = cfg.switch_deg["impact_zone"]
    hi = cfg.sensing.switch_end_deg["impact_zone"] + cfg.sensing.switch_hysteresis_deg
    for o in outcomes:
        win = (ts >= o.start_ns) & (ts <= o.end_ns)
        tw, aw = ts[win], ang[win]
        first = int(np.argmax(aw > 150.0))
        seg_t, seg_a = tw[first:first + 200], aw[first:first + 200]
        t_lo = np.interp(lo, seg_a, seg_t)
        t_hi = np.interp(hi, seg_a, seg_t)
        omega = math.radians(hi - lo) / ((t_hi - t_lo) * 1e-9)
        pot_speed = omega * cfg.sensing.swing_radius_mm * 1e-3
        assert o.report["swing_speed_mps"] == pytest.approx(pot_speed, rel=0.01)


def test_same_seed_same_log(tmp_path) -> None:
    a, *_ = run_session(tmp_path / "a", seed=5, locations=(700.0,))
    b, *_ = run_session(tmp_path / "b", seed=5, locations=(700.0,))
    assert a.read_bytes() == b.read_bytes()


def test_killed_session_keeps_completed_shots(tmp_path) -> None:
    exe = Path(sys.executable).with_name("batrig")
    proc = subprocess.Popen(
        [str(exe), "session", "--bat", "ash", "--ball", "traditional", "--swing-speed", "22",
         "--pitch-speed", "27", "--locations", "650:750:25", "--log", str(tmp_path), "--json"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    part = tmp_path / "session-ash-seed0.mcap.part"
    wait_for_a_logged_shot(proc, part)  # one shot flushed: then interrupt mid-session
    proc.send_signal(signal.SIGINT)
    proc.wait(timeout=60)
    final = tmp_path / "session-ash-seed0.mcap"
    assert final.exists() and not part.exists()
    info = log_info(final)
    assert info["shots"] >= 1 and info["interrupted"] and not info["complete"]
    done = subprocess.run([str(exe), "log", "info", str(final), "--json"],
                          capture_output=True, text=True, check=False)
    assert done.returncode == 0 and '"interrupted": true' in done.stdout


@pytest.mark.parametrize(
    ("change", "fragment"),
    [
        (("--bat", "balsa"), "balsa"),
        (("--locations", "900"), "900"),
        (("--pitch-speed", "95"), "pitching machine"),
        (("--swing-speed", "60"), "drive"),
    ],
)
def test_bad_session_input(capsys, tmp_path, change, fragment) -> None:
    args = {"--bat": "ash", "--ball": "traditional", "--swing-speed": "22",
            "--pitch-speed": "27", "--locations": "700", "--log": str(tmp_path)}
    args[change[0]] = change[1]
    argv = ["session"] + [x for kv in args.items() for x in kv]
    assert_user_error(*run(capsys, *argv), fragment)
    assert list(tmp_path.iterdir()) == []  # no log left that looks complete (none at all)


def _interrupted_session(log_dir: Path, interrupt) -> tuple[Path, Session]:
    """Step a logged session until interrupt(session, frames seen) says to press Ctrl-C
    inside the log's frame hook (where sigint_deferred re-raises a held Ctrl-C)."""
    machine = load_machine()
    cfg = plc_config(calibrate(machine, BAT), machine, BAT)
    meta = {"bat": "ash", "ball": "traditional", "machine": "default", "seed": "0"}
    rec = open_session_log(log_dir, meta, BAT, BALL, machine, cfg, start_ns=START_NS)
    seen, fired = [0], []
    with pytest.raises(KeyboardInterrupt), rec, Session(machine, BAT, BALL, cfg, seed=0) as s:
        def on_frame(t, msg, sender) -> None:
            rec.can_frame(t, msg, sender)
            seen[0] += 1
            if not fired and interrupt(s, seen[0]):
                fired.append(seen[0])  # once: the session's close logs on
                raise KeyboardInterrupt
        s.on_frame = on_frame
        rec.attach_session(s)
        s.shot(1, ShotPlan(700.0, 22.0, 27.0))
    return rec.path, s


def test_an_interrupted_log_holds_each_frame_once(tmp_path: Path) -> None:
    path, _ = _interrupted_session(tmp_path, lambda s, n: n == 2000)
    frames = [(t, m.arbitration_id, bytes(m.data)) for t, m in iter_timed_frames(path)]
    assert len(frames) > 2000 and len(set(frames)) == len(frames)  # the rest closed in, none twice
    assert all(a[0] <= b[0] for a, b in zip(frames, frames[1:], strict=False))


def test_an_interrupted_log_holds_the_last_steps_events(tmp_path: Path) -> None:
    # Ctrl-C while the frames of the step whose scan made the first state change are
    # logged: that step's events still reach the log when the session closes.
    path, s = _interrupted_session(tmp_path, lambda s, n: len(s.program.events) > 0)
    logged = [b["message"] for _, _, b in iter_messages(path, [lt.PLC_LOG]) if b["name"] == "plc"]
    assert logged and logged == [e.text for e in s.program.events]
