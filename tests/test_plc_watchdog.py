"""The scan watchdog as a configured value: TOML, `batrig plc --watchdog-ms`, bad values."""

from __future__ import annotations

import re
import time
import tomllib
import uuid
from dataclasses import replace

import can
import pytest

from plc.config import WATCHDOG_MS, config_from_dict, dumps, load_config, write_config
from plc.runtime import MS_NS, ScanRuntime

from .cli_helpers import assert_user_error, run, run_json
from .plc_field import plc_config


def test_toml_round_trip(tmp_path) -> None:
    cfg = replace(plc_config(), watchdog_ms=25.5)
    write_config(cfg, tmp_path / "plc.toml")
    back = load_config(tmp_path / "plc.toml")
    # the file keeps 9 digits (plc.config._fmt): what it writes is what it reads back
    assert back.watchdog_ms == 25.5 and dumps(back) == dumps(cfg)


def test_a_file_without_it_gets_the_default() -> None:
    text = re.sub(r"\[runtime\][^\[]*", "", dumps(replace(plc_config(), watchdog_ms=3.0)))
    assert "watchdog_ms" not in text
    assert config_from_dict(tomllib.loads(text)).watchdog_ms == WATCHDOG_MS


@pytest.mark.parametrize("value", ["nan", "0.0", "-4.0", "inf"])
def test_bad_value_in_the_file(capsys, tmp_path, value) -> None:
    path = tmp_path / "plc.toml"
    path.write_text(dumps(plc_config()).replace("watchdog_ms = 10.0", f"watchdog_ms = {value}"))
    assert_user_error(*run(capsys, "plc", "--interface", "virtual", "--channel", "x",
                           "--config", str(path), "--duration", "0.1"), "watchdog_ms")


@pytest.fixture
def cfg_path(tmp_path):
    path = tmp_path / "plc.toml"
    write_config(plc_config(), path)
    return path


@pytest.mark.parametrize("value", ["nan", "0", "-1", "0.5", "inf"])
def test_bad_value_on_the_command_line(capsys, cfg_path, value) -> None:
    # 0.5 ms is below the 1 ms scan: the watchdog would trip on every scan.
    assert_user_error(*run(capsys, "plc", "--interface", "virtual", "--channel", "x",
                           "--config", str(cfg_path), "--watchdog-ms", value,
                           "--duration", "0.1"), "--watchdog-ms", "scan time")


def test_the_command_line_overrides_the_file(capsys, cfg_path) -> None:
    data = run_json(capsys, "plc", "--interface", "virtual", "--channel",
                    f"wd-{uuid.uuid4()}", "--config", str(cfg_path), "--duration", "0.2",
                    "--watchdog-ms", "40", "--no-rt")
    assert data["watchdog_ms"] == 40.0 and data["rt_policy"]["requested"] is False
    data = run_json(capsys, "plc", "--interface", "virtual", "--channel",
                    f"wd-{uuid.uuid4()}", "--config", str(cfg_path), "--duration", "0.2",
                    "--no-rt")
    assert data["watchdog_ms"] == WATCHDOG_MS


class Slow:
    """One scan of 8 ms (a sleep: at least that long), the rest empty."""

    def __init__(self) -> None:
        self.n = 0

    def scan(self, image, now_ns: int) -> None:
        self.n += 1
        if self.n == 20:
            time.sleep(0.008)


def test_the_runtime_trips_on_its_watchdog() -> None:
    bus = can.Bus(interface="virtual", channel=f"wd-{uuid.uuid4()}")
    try:
        rt = ScanRuntime(bus, Slow(), scan_ns=MS_NS, watchdog_ns=4 * MS_NS)
        stats = rt.run_realtime(duration_s=0.1)
    finally:
        bus.shutdown()
    # The 8 ms scan is past the 4 ms watchdog; the program is told (image.overruns).
    assert stats.watchdog_trips >= 1 and rt.image.overruns == stats.watchdog_trips
    assert stats.summary()["watchdog_ms"] == 4.0
    with pytest.raises(ValueError, match="watchdog"):
        ScanRuntime(None, Slow(), scan_ns=MS_NS, watchdog_ns=MS_NS // 2)  # type: ignore[arg-type]
