"""The toolkit's compiled MPC as a step server over a pipe, for ``benchmarks/acados_peer.py``.

Run in the project's environment.  The benchmark runs each solver in its own
process, both waiting on the closed loop (the plant runs in the benchmark's
process): on a loaded machine a process that mostly waits is scheduled at once
when it wakes, one that computes all the time is preempted more often, so a
solver timed in the plant's process would count more of the machine's load in
its wall-clock times than one in a server.

Protocol (little-endian float64 on stdin/stdout): one JSON line in (road,
speed), ``ready <json>`` out; then messages of 1 + 1 + ny + na doubles
[kind, t, y, forces]: kind 0 is ``update(t, y)``, answered with [a (na);
step wall s; step CPU s; update wall s; events; x̃0 (nxt); R (4 · N (d + 1),
column-major)] — the forces, the compiled RTI step's times, the whole update's
wall time, the MPC's events (fallbacks) so far and the problem the step
solved; kind 1 is ``applied(forces)`` and kind 2 ``reset()``, each answered
with one double.  An empty read ends it.
"""

from __future__ import annotations

import json
import sys
import time

import numpy as np

from controllers import MPC, ExactRoad, MPCSettings
from scenarios.experiments.road_names import make_road
from suspension import TruckModel


class TimedSQP:
    """The MPC's SQP with each solve timed by the wall clock and the thread's CPU clock."""

    def __init__(self, sqp) -> None:
        self.sqp, self.wall, self.cpu = sqp, 0.0, 0.0

    def __getattr__(self, name):
        return getattr(self.sqp, name)

    def solve(self, it, R) -> int:
        cpu, tic = time.thread_time(), time.perf_counter()
        try:
            return self.sqp.solve(it, R)
        finally:
            self.wall = time.perf_counter() - tic
            self.cpu = time.thread_time() - cpu


class RecordingMPC(MPC):
    """The toolkit's MPC, unchanged, keeping the stage state its solve starts from."""

    def _warm_start(self, xt: np.ndarray) -> None:
        self.xt = np.array(xt, dtype=float)
        super()._warm_start(xt)


def _read_exact(stream, n: int) -> bytes | None:
    data = b""
    while len(data) < n:
        chunk = stream.read(n - len(data))
        if not chunk:
            return None
        data += chunk
    return data


def main() -> None:
    stdin, stdout = sys.stdin.buffer, sys.stdout.buffer
    config = json.loads(stdin.readline())
    model = TruckModel()
    road = make_road(config["road"], config["speed"])
    # no tyre-unloading bound: the acados transcription has the travel and rate bounds only
    settings = MPCSettings(time_budget=None, backend="compiled", tyre_contact_margin=None)
    mpc = RecordingMPC(model, ExactRoad(road, model.wheelbase), settings)
    if mpc.backend != "compiled":
        raise SystemExit(f"the toolkit's compiled backend is not available ({mpc.backend})")
    mpc.sqp = timed = TimedSQP(mpc.sqp)
    ny, na = len(mpc.measurements), model.n_a
    info = {
        "library": mpc.build_info.path.name,
        "cached": mpc.build_info.cached,
        "blasfeo": _loaded_blasfeo(),
        "ny": ny,
    }
    stdout.write(("ready " + json.dumps(info) + "\n").encode())
    stdout.flush()
    n_in = 2 + ny + na
    while True:
        data = _read_exact(stdin, 8 * n_in)
        if data is None:
            break
        v = np.frombuffer(data, dtype="<f8")
        kind, t, y, forces = int(v[0]), float(v[1]), v[2 : 2 + ny].copy(), v[2 + ny :].copy()
        if kind == 0:
            tic = time.perf_counter()
            a = mpc.update(t, y)
            took = time.perf_counter() - tic
            R = mpc.problem.road_parameters(mpc.road_knowledge, t + mpc.latency, mpc.preview)
            events = float(len(mpc.events))
            out = np.r_[a, timed.wall, timed.cpu, took, events, mpc.xt, R.ravel(order="F")]
        elif kind == 1:
            mpc.applied(forces)
            out = np.zeros(1)
        else:
            mpc.reset()
            out = np.zeros(1)
        stdout.write(np.asarray(out, dtype="<f8").tobytes())
        stdout.flush()


def _loaded_blasfeo() -> str:
    """The BLASFEO library this process has loaded (the casadi wheel's, or another)."""
    import os

    with open("/proc/self/maps") as maps:
        paths = {line.split()[-1] for line in maps if "blasfeo" in line and "/" in line}
    names = sorted(p for p in paths if "casadi_blas" not in p)
    return ", ".join(os.path.realpath(p) for p in names) or "none"


if __name__ == "__main__":
    main()
