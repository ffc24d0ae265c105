"""The log format: strict reading, one-line errors naming file, column, value and rule."""

import numpy as np
import pytest

from tsmdob.identify import MIN_SAMPLES, LogError, RigLog, read_log, write_log


def _csv(tmp_path, text, name="log.csv"):
    path = tmp_path / name
    path.write_text(text)
    return path


def _rows(n=MIN_SAMPLES, header="time_s,voltage_V,force_N"):
    return header + "\n" + "".join(f"{k * 1e-4:g},{k % 3},{0.5 * k:g}\n" for k in range(n))


def test_round_trip_keeps_the_numbers(tmp_path):
    t = np.arange(50) * 5e-5
    cols = {"time_s": t, "force_N": np.sin(t * 100), "voltage_V": np.cos(t * 100)}
    log = read_log(write_log(cols, tmp_path / "a.csv"))
    assert list(log.columns) == ["time_s", "voltage_V", "force_N"]  # the documented order
    np.testing.assert_allclose(log["force_N"], cols["force_N"], rtol=1e-11, atol=1e-15)
    assert not list(tmp_path.glob("*.tmp"))


def test_comments_and_blank_lines_are_skipped(tmp_path):
    log = read_log(_csv(tmp_path, "# rig 2, 2025-07-01\n\n" + _rows()))
    assert log.time.size == MIN_SAMPLES


@pytest.mark.parametrize("text, match", [
    (_rows(header="time_s,voltage_V,forse_N"), r"log.csv: unknown column 'forse_N' \(allowed: time_s, voltage_V"),
    (_rows(header="t,voltage_V,force_N"), "unknown column 't'"),
    (_rows(header="voltage_V,force_N,current_A"), "missing column 'time_s'"),
    (_rows(header="time_s,voltage_V,voltage_V"), "column 'voltage_V' appears twice"),
    (_rows(MIN_SAMPLES - 1), f"must have at least {MIN_SAMPLES} rows, got {MIN_SAMPLES - 1}"),
    (_rows().replace("\n0.0003,", "\n0.0001,", 1), r"'time_s' must be strictly increasing, got 0.0001 at row 4"),
    (_rows().replace(",1.5\n", ",nan\n", 1), r"column 'force_N' row 4 must be a finite number, got 'nan'"),
    (_rows().replace(",1.5\n", ",1.5x\n", 1), r"column 'force_N' row 4 must be a number, got '1.5x'"),
    (_rows().replace(",1.5\n", ",1.5,7\n", 1), "row 4 has 4 values, the header names 3 columns"),
    ("", "is empty"),
    ("time_s\n" + "".join(f"{k}\n" for k in range(30)), "has only 'time_s'"),
])
def test_bad_logs_are_refused_by_name(tmp_path, text, match):
    with pytest.raises(LogError, match=match) as err:
        read_log(_csv(tmp_path, text))
    assert "\n" not in str(err.value) and str(tmp_path / "log.csv") in str(err.value)


def test_missing_file_and_missing_columns(tmp_path):
    with pytest.raises(LogError, match="no such file"):
        read_log(tmp_path / "nope.csv")
    log = RigLog({"time_s": np.arange(30.0), "force_N": np.ones(30)}, source="rig.csv")
    with pytest.raises(LogError, match="rig.csv: the capstan fit needs the column 'tension_in_N', which is missing "
                                       r"\(the log has time_s, force_N\)"):
        log.require("tension_in_N", purpose="the capstan fit")
