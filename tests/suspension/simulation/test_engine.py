"""What the closed-loop engines share (suspension/simulation/engine.py): the schedule by
which a command takes effect after its delay.
"""

from __future__ import annotations

import numpy as np

from suspension.hardware.actuator import Actuation


def test_command_schedule_is_the_rule_a_command_acts_from_its_delay_on():
    # against the plain rule: commands[k + d:] = command, every sample, on random runs
    from suspension.hardware.actuator import IDEAL_ACTUATOR
    from suspension.simulation.engine import CommandSchedule

    rng = np.random.default_rng(2)
    for trial in range(200):
        n, hold = int(rng.integers(5, 60)), int(rng.integers(1, 6))
        measured = trial % 2 == 0
        latency = 0.0 if measured else 0.002 * int(rng.integers(0, 8))
        act = Actuation(IDEAL_ACTUATOR, latency=latency, measured_latency=measured)
        schedule, plain = CommandSchedule(n, 2, act, 0.002), np.zeros((n, 2))
        for k in range(0, n, hold):
            command = rng.integers(0, 2, 2).astype(float)  # repeats: runs must merge
            compute = float(rng.uniform(0, 0.02))
            assert np.array_equal(schedule.in_effect(k), plain[k - 1] if k else np.zeros(2))
            plain[k + act.delay_intervals(0.002, compute) :] = command
            schedule.take(k, command, compute)
            kb = min(k + hold, n)
            block = plain[k:kb]
            change = [0, *(np.flatnonzero(np.any(block[1:] != block[:-1], axis=1)) + 1), kb - k]
            runs = schedule.pieces(k, kb)
            assert [(i, j) for i, j, _ in runs] == [
                (k + a, k + b) for a, b in zip(change[:-1], change[1:])
            ]
            assert all(np.array_equal(c, plain[i]) for i, _, c in runs)
        assert np.array_equal(schedule.commands, plain)
