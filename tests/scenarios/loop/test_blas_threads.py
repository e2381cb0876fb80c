"""A fresh process gives an LQG run the same numbers with every core or one BLAS thread.

The libraries load their BLAS lazily (SciPy and Slycot each ship an OpenBLAS of
their own); one loaded after the toolkit limited BLAS to one thread would run on
every core.  Only a fresh process shows it: by the time a test suite runs, every
library is loaded.
"""

import os
import subprocess
import sys

import pytest

RUN = """
from suspension import ISO8608Road, TruckModel
from controllers import make_controller
from scenarios import run_closed_loop
model, road = TruckModel(), ISO8608Road("C", speed=20.0, seed=1)
run = run_closed_loop(model, road, make_controller("lqg", model, road), 2.0, engine="fixed-step")
print(repr(run.scorecard.a_w), repr(run.scorecard.actuator_rms))
"""
ONE_THREAD = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


@pytest.mark.slow
@pytest.mark.skipif((os.cpu_count() or 1) < 2, reason="one core: BLAS has one thread anyway")
def test_an_lqg_run_in_a_fresh_process_does_not_depend_on_blas_threads():
    def run(env):
        done = subprocess.run(
            [sys.executable, "-c", RUN], capture_output=True, text=True, env=env, timeout=300
        )
        assert done.returncode == 0, done.stderr[-2000:]
        return done.stdout.split()

    every_core = {k: v for k, v in os.environ.items() if k not in ONE_THREAD}
    one = {**every_core, **dict.fromkeys(ONE_THREAD, "1")}
    assert run(every_core) == run(one)
