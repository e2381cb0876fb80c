"""The generated C driver (suspension/codegen/driver.py): fourth order to the toolkit's
own run, its warnings and its build from the command line.
"""

import json
import shutil
import subprocess

import numpy as np
import pytest

from scenarios.cli import main
from suspension import PaperRoad, TruckModel, simulate
from suspension.codegen import build_driver, run_driver


@pytest.fixture(scope="module")
def reference():
    """p9 every 10 ms for 5 s on the paper road, tight tolerances (error ~1e-13 m)."""
    result = simulate(
        TruckModel(), PaperRoad(), 5.0, "state-space", dt_out=0.01, rtol=1e-12, atol=1e-14
    )
    return result["p9"]


pytestmark = pytest.mark.skipif(
    not any(shutil.which(c) for c in ("cc", "gcc", "clang")), reason="no C compiler"
)


@pytest.mark.slow
def test_driver_p9_converges_at_fourth_order_to_the_toolkit(built, reference):
    driver = built["made"].driver
    steps = (0.01, 0.005, 0.0025)
    runs = [run_driver(driver, h, 5.0, round(0.01 / h))[1] for h in steps]
    errors = [float(np.max(np.abs(p9 - reference))) for p9 in runs]
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    assert np.all((ratios > 12) & (ratios < 22)), (errors, ratios)  # 2^4 = 16
    # the step-size error estimate (Richardson) accounts for the whole error
    estimate = float(np.max(np.abs(runs[1] - runs[2]))) * 16 / 15
    assert 0.7 < errors[1] / estimate < 1.4
    assert errors[-1] < 1e-10


@pytest.mark.slow
def test_driver_says_when_a_slope_jump_falls_inside_a_step(built):
    proc = subprocess.run(
        [str(built["made"].driver), "0.007", "0.21"], capture_output=True, text=True, check=True
    )
    assert "slope jumps at t = 0.15 s" in proc.stderr
    bad = subprocess.run([str(built["made"].driver), "-1"], capture_output=True, text=True)
    assert bad.returncode == 2 and "h (step, s) must be a finite number > 0" in bad.stderr


def test_driver_stops_where_rk4_goes_unstable_instead_of_printing_nan(built):
    """h = 0.05 s printed "20 nan" and exited 0."""
    proc = subprocess.run(
        [str(built["made"].driver), "0.05", "20", "40"], capture_output=True, text=True
    )
    assert proc.returncode == 1 and "not finite" in proc.stderr and "too long" in proc.stderr
    assert "nan" not in proc.stdout.lower()


@pytest.mark.slow
def test_cli_writes_the_sources_and_says_how_to_build(tmp_path, capsys):
    assert main(["codegen", str(tmp_path / "c"), "--tyre-contact", "lift-off", "--json"]) == 0
    record = json.loads(capsys.readouterr().out)
    assert [f.rsplit("/", 1)[1] for f in record["files"]] == [
        "truck_model.c",
        "truck_model.h",
        "main.c",
    ]
    assert "truck_ggl_jacobian" in record["functions"] and record["driver"] is None
    assert "'lift-off'" in (tmp_path / "c" / "truck_model.h").read_text()
    exe = build_driver(tmp_path / "c")
    t, p9 = run_driver(exe, 0.01, 0.5)
    assert t[-1] == pytest.approx(0.5) and np.all(np.isfinite(p9))
