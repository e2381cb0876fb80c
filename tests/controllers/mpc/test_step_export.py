"""The MPC's RTI step exported as C (controllers/mpc/step_export.py): built from the files
alone with the command BUILD.txt gives, it takes the toolkit's own iterate, packed as
mpc_step_layout.h says, to the toolkit's next iterate and force."""

from __future__ import annotations

import re
import shlex
import shutil
import subprocess

import casadi as ca
import numpy as np
import pytest

from controllers import make_controller
from controllers.mpc.sqp_step import GaussNewtonSQP
from controllers.mpc.stage_qp import pack
from controllers.mpc.step_export import FILES, export_mpc_step
from scenarios.loop import run_closed_loop
from suspension import TruckModel
from suspension.roads import ISO8608Road

pytestmark = pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler")


def _macros(text: str) -> dict[str, float]:
    return {k: float(v) for k, v in re.findall(r"#define (MPC_\w+) (\S+)", text)}


@pytest.mark.slow
def test_the_exported_step_built_from_its_files_is_the_toolkits(tmp_path):
    model, road = TruckModel(), ISO8608Road("C", speed=20.0)
    mpc = make_controller("mpc", model, road)
    run_closed_loop(model, road, mpc, 0.6, engine="fixed-step")  # an iterate mid-run
    layout = export_mpc_step(mpc, tmp_path / "mpc")
    assert sorted(p.name for p in layout.parent.iterdir()) == sorted(FILES)
    m = _macros(layout.read_text())
    dm = mpc.problem.dims
    assert m["MPC_NV"] == m["MPC_NW"] + m["MPC_NK"] + m["MPC_NR"]
    assert (m["MPC_N"], m["MPC_NXT"], m["MPC_NA"]) == (dm.N, dm.nxt, dm.na)
    command = (layout.parent / "BUILD.txt").read_text().splitlines()
    build = next(line.strip() for line in command if line.strip().startswith("cc "))
    subprocess.run(shlex.split(build), cwd=layout.parent, check=True)
    step = ca.external("mpc_step", str(layout.parent / "libmpc_step.so"))
    # the toolkit's own step (its Python SQP) from the same iterate and road
    it = mpc.iterate
    R = mpc.problem.road_parameters(mpc.road_knowledge, 0.6 + mpc.latency)
    v = pack(it, R, np.zeros(int(m["MPC_NV"])))
    got = np.array(step(v)[0]).ravel()
    assert got.size == m["MPC_NNEXT"]
    reference = GaussNewtonSQP(mpc.problem)
    it_py = type(it)(it.W.copy(), it.K.copy())
    reference.step(it_py, R)
    n_w = int(m["MPC_NW"])
    np.testing.assert_allclose(got[:n_w], it_py.W, rtol=1e-6, atol=1e-9)
    nxt, na = int(m["MPC_NXT"]), int(m["MPC_NA"])
    force = got[nxt : nxt + na] * m["MPC_FORCE_SCALE"]
    np.testing.assert_allclose(force, it_py.forces(dm)[0] * m["MPC_FORCE_SCALE"], rtol=1e-6)
    assert np.abs(force).max() > 10.0  # a real command


def test_only_an_mpc_is_exported(tmp_path):
    lqg = make_controller("lqg", TruckModel(), ISO8608Road("C", speed=20.0))
    with pytest.raises(TypeError, match="must be an MPC"):
        export_mpc_step(lqg, tmp_path)
