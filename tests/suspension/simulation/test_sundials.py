"""The SUNDIALS integration (suspension/simulation/sundials.py): a Ctrl-C inside it is an
interrupt, not a solver failure.
"""

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from suspension import TruckModel, simulate
from suspension.roads import PaperRoad


@pytest.mark.slow
@pytest.mark.skipif(os.name != "posix", reason="SIGINT delivery is POSIX")
def test_ctrl_c_inside_the_integrator_is_an_interrupt_not_a_solver_failure(tmp_path):
    # a long open-loop run spends its time inside SUNDIALS: the interrupt lands in C code
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "scenarios.cli",
            "simulate",
            "--road",
            "iso:D",
            "--t-end",
            "2000",
            "--rtol",
            "1e-7",
            "--atol",
            "1e-9",
            "--plot",
            "",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=tmp_path,
    )
    time.sleep(4.0)
    assert proc.poll() is None, "the run ended before it could be interrupted"
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 130, err
    assert err.strip().splitlines()[-1] == "interrupted"
    assert "failed" not in err and "Traceback" not in err


@pytest.fixture(scope="module")
def tight_paper_run():
    return simulate(TruckModel(), PaperRoad(), 10.0, "state-space", rtol=1e-10, atol=1e-11)


@pytest.mark.parametrize("formulation, rtol", [("ggl", 1.0), ("index1", 0.3), ("ggl", 0.1)])
def test_the_looseness_warning_quotes_what_a_loose_run_really_does(
    tight_paper_run, formulation, rtol
):
    """The warning's bound is measured, not a guess ("several per cent" was 13 %): a
    loose run is off by the tabulated fraction, within the bound the warning quotes."""
    from suspension.simulation.sundials import LOOSE_RTOL_ERRORS, loose_error_bounds

    with pytest.warns(RuntimeWarning, match="is loose") as record:
        loose = simulate(TruckModel(), PaperRoad(), 10.0, formulation, rtol=rtol)
    ref = tight_paper_run.p
    measured = np.abs(loose.p - ref).max() / np.ptp(ref, axis=0).max()
    assert measured == pytest.approx(LOOSE_RTOL_ERRORS[formulation][rtol], rel=0.05)
    bounds = loose_error_bounds(rtol)
    assert measured <= bounds[formulation] * 1.05
    dae = max(v for k, v in bounds.items() if k != "state-space")
    (message,) = [str(w.message) for w in record if "is loose" in str(w.message)]
    assert f"up to {100 * dae:.0f} %" in message and "\n" not in message


@pytest.mark.parametrize("rtol", [1e-15, 1e-20])
def test_a_tolerance_below_double_precision_is_refused(rtol):
    """rtol 1e-20 ran as if it were 1e-4 (atol governed), and said nothing."""
    from suspension import IntegratorSettings

    with pytest.raises(ValueError, match=r"rtol must be in \[1e-14, 1e3\).*double precision"):
        IntegratorSettings(rtol=rtol)
    assert IntegratorSettings(rtol=1e-14).rtol == 1e-14


def test_a_loose_atol_is_warned_about_with_what_it_measured():
    """atol 1 ran without a word and put the rear tyre's dynamic load peak 35 % off: the
    truck moves by millimetres.  The warning's figures are re-measured here."""
    import warnings

    def peak(atol):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            res = simulate(TruckModel(), PaperRoad(), 4.0, "state-space", atol=atol)
        return np.abs(res.tyre_loads[:, 0] - res.tyre_loads[0, 0]).max()

    tight = simulate(TruckModel(), PaperRoad(), 4.0, "state-space", rtol=1e-9, atol=1e-9)
    ref = np.abs(tight.tyre_loads[:, 0] - tight.tyre_loads[0, 0]).max()
    assert abs(peak(1e-5) / ref - 1) < 0.005  # the default: 0.2 %
    assert peak(1e-4) / ref - 1 == pytest.approx(0.24, abs=0.02)
    assert 1 - peak(1.0) / ref == pytest.approx(0.35, abs=0.02)
    with pytest.warns(RuntimeWarning, match=r"atol = 0.0001 is loose.*24 %.*35 %"):
        simulate(TruckModel(), PaperRoad(), 0.1, "state-space", atol=1e-4)
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        simulate(TruckModel(), PaperRoad(), 0.1, "state-space", atol=3e-5)  # no warning
