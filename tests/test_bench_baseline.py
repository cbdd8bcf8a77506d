"""bench/baseline.py's pairing of old and new runs: how several runs make one result."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

_SPEC = importlib.util.spec_from_file_location(
    "bench_baseline", Path(__file__).resolve().parent.parent / "bench" / "baseline.py")
baseline = importlib.util.module_from_spec(_SPEC)
_SPEC.loader.exec_module(baseline)


def test_the_median_of_each_number_and_the_first_of_the_rest() -> None:
    runs = [{"s": 3.0, "n": 5, "ok": True, "code": "a", "part": {"x": 1.0}, "rows": [1]},
            {"s": 1.0, "n": 7, "ok": False, "code": "b", "part": {"x": 9.0}, "rows": [2]},
            {"s": 2.0, "n": 6, "ok": False, "code": "c", "part": {"x": 4.0}, "rows": [3]}]
    assert baseline.median_result(runs) == {"s": 2.0, "n": 6, "ok": True, "code": "a",
                                            "part": {"x": 4.0}, "rows": [1]}


@pytest.mark.parametrize("raw", ["0", "-1", "two", "1.5", ""])
def test_a_bad_pair_count_is_refused_in_one_line(raw: str, monkeypatch: pytest.MonkeyPatch,
                                                 capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.setenv("BATRIG_BENCH_PAIRS", raw)
    with pytest.raises(SystemExit) as stop:
        baseline.bench_pairs()
    assert stop.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"BATRIG_BENCH_PAIRS={raw!r} is not allowed" in err


def test_the_pair_count_defaults_to_one(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("BATRIG_BENCH_PAIRS", raising=False)
    assert baseline.bench_pairs() == 1
