"""Machine-speed calibration: a positive factor, stored and found again on this machine."""

from __future__ import annotations

import json

import pytest

from orderbench import calibration
from orderbench.cli import main


def test_calibration_gives_a_positive_factor_and_normalises():
    """The factor is the geometric mean of reference/measured; normalised = raw * factor."""
    cal = calibration.calibrate(repeats=1)
    ratios = [cal.reference_seconds[k] / cal.kernel_seconds[k] for k in cal.kernel_seconds]
    assert set(cal.kernel_seconds) == {"scalar", "vector"}
    assert cal.speed_factor == pytest.approx((ratios[0] * ratios[1]) ** 0.5)
    assert cal.normalised(2.0) == pytest.approx(2.0 * cal.speed_factor)


def test_kernels_compute_fixed_answers():
    """The workload is fixed: the same tour length and DP optimum on every machine."""
    assert calibration._scalar_kernel() == calibration._scalar_kernel()
    assert calibration._vector_kernel() == pytest.approx(calibration._vector_kernel(), abs=0)


def test_stored_calibration_is_loaded_only_for_this_machine_and_workload(tmp_path):
    """save/load round trip; another machine's or workload's file is ignored."""
    cal = calibration.Calibration(1.25, {"scalar": 0.08, "vector": 0.08},
                                  dict(calibration.REFERENCE_SECONDS),
                                  calibration.WORKLOAD_VERSION, calibration._machine(), "now")
    path = calibration.save(cal, tmp_path / "c.json")
    assert calibration.load(path) == cal
    other = dict(cal.to_dict(), machine="another machine")
    path.write_text(json.dumps(other))
    assert calibration.load(path) is None
    path.write_text("{not json")
    assert calibration.load(path) is None
    assert calibration.load(tmp_path / "missing.json") is None


def test_cli_stores_the_factor(tmp_path, capsys):
    """orderbench calibrate --repeats 1 -o FILE --json prints and stores the calibration."""
    out = tmp_path / "cal.json"
    assert main(["calibrate", "--repeats", "1", "-o", str(out), "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed["speed_factor"] > 0 and calibration.load(out) is not None
    assert main(["calibrate", "--repeats", "0", "-o", str(out)]) == 2
