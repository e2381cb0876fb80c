"""The SUNDIALS integration (suspension/simulation/sundials.py): a Ctrl-C inside it is an
interrupt, not a solver failure.
"""

import os
import signal
import subprocess
import sys
import time

import pytest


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
