"""An independent plain-NumPy transcription of the state-space equations.

Written by hand from the reference equations, separately from the symbolic
model in :mod:`suspension.truck.model`: a dense 10 × 10 solve instead of the
Sherman–Morrison update, hand-written derivatives instead of CasADi's.  It
serves two purposes: a cross-check of the symbolic model (two routes to the
same right-hand side) and the SciPy ``solve_ivp`` baseline of the benchmarks.
Use :class:`suspension.TruckModel` for anything else.
"""

from __future__ import annotations

import numpy as np

from suspension.truck.parameters import TruckParameters

#: Indices of q = (p1..p9, p11) in p.
Q_INDICES = (0, 1, 2, 3, 4, 5, 6, 7, 8, 10)


class NumpyStateSpace:
    """Right-hand side ẋ = F(t, x) of the 20-state ODE for SciPy integrators.

    Parameters
    ----------
    Feq : dict
        Nominal forces (from ``TruckModel().equilibrium.Feq``).
    road : callable
        ``road(t) -> (u_rear, u_front, u_rear_dot, u_front_dot)``.
    parameters : TruckParameters, optional
        Physical constants.
    """

    def __init__(self, Feq: dict[str, float], road, parameters: TruckParameters | None = None):
        self.P = parameters if parameters is not None else TruckParameters()
        self.Feq = dict(Feq)
        self.road = road
        self.m = np.array(self.P.masses)
        self.n_calls = 0

    def __call__(self, t: float, x: np.ndarray) -> np.ndarray:
        self.n_calls += 1
        P, Feq = self.P, self.Feq
        q, qd = x[:10], x[10:]
        p = np.empty(11)
        v = np.empty(11)
        p[list(Q_INDICES)] = q
        v[list(Q_INDICES)] = qd
        s4, c4, s11, c11 = np.sin(p[3]), np.cos(p[3]), np.sin(p[10]), np.cos(p[10])
        # p10 from the hinge constraint, and its velocity
        p[9] = p[2] + P.az1 * s4 + P.az2 * c4 - P.ez1 * s11 + P.ez2 * c11 - P.hz
        dphi4 = P.az1 * c4 - P.az2 * s4
        dphi11 = -P.ez1 * c11 - P.ez2 * s11
        v[9] = v[2] + dphi4 * v[3] + dphi11 * v[10]
        ur, uf, urd, ufd = self.road(t)
        s6, c6, s8, c8 = np.sin(p[5]), np.cos(p[5]), np.sin(p[7]), np.cos(p[7])

        def lin(k, d, Fq, x_, xd):
            return k * x_ + d * xd - Fq

        F10 = lin(P.k10, P.d10, Feq["10"], p[0] - ur, v[0] - urd)
        F20 = lin(P.k20, P.d20, Feq["20"], p[1] - uf, v[1] - ufd)
        F34 = lin(
            P.k34,
            P.d34,
            Feq["34"],
            p[4] + P.b34 * s6 - p[2] + P.a34 * s4,
            v[4] + P.b34 * c6 * v[5] - v[2] + P.a34 * c4 * v[3],
        )
        F43 = lin(
            P.k43,
            P.d43,
            Feq["43"],
            p[4] - P.b43 * s6 - p[2] + P.a43 * s4,
            v[4] - P.b43 * c6 * v[5] - v[2] + P.a43 * c4 * v[3],
        )
        F35 = lin(
            P.k35,
            P.d35,
            Feq["35"],
            p[6] + P.c35 * s8 - p[2] + P.a35 * s4,
            v[6] + P.c35 * c8 * v[7] - v[2] + P.a35 * c4 * v[3],
        )
        F53 = lin(
            P.k53,
            P.d53,
            Feq["53"],
            p[6] - P.c53 * s8 - p[2] + P.a53 * s4,
            v[6] - P.c53 * c8 * v[7] - v[2] + P.a53 * c4 * v[3],
        )
        F56 = lin(
            P.k56, P.d56, Feq["56"], p[8] - p[6] + P.c56 * s8, v[8] - v[6] + P.c56 * c8 * v[7]
        )
        F37 = lin(
            P.k37,
            P.d37,
            Feq["37"],
            p[9] - P.e37 * s11 - P.ez2 * c11 - p[2] + P.a37 * s4,
            v[9] - P.e37 * c11 * v[10] + P.ez2 * s11 * v[10] - v[2] + P.a37 * c4 * v[3],
        )
        paA = P.pa * P.A

        def pneumatic(Fq, l, x_):
            return (Fq + paA) * ((1 + P.s * l) / (1 + P.s * (x_ + l))) ** P.kappa - paA

        x13 = p[2] + P.a13 * s4 - p[0]
        x23 = p[2] - P.a23 * s4 - p[1]
        F13 = pneumatic(Feq["13"], P.l13, x13) + P.d13 * (v[2] + P.a13 * c4 * v[3] - v[0])
        F23 = pneumatic(Feq["23"], P.l23, x23) + P.d23 * (v[2] - P.a23 * c4 * v[3] - v[1])
        g = P.gravity
        m = self.m
        f = np.array(
            [
                -F10 + F13 - m[0] * g,
                -F20 + F23 - m[1] * g,
                -F13 - F23 + F34 + F43 + F35 + F53 + F37 - m[2] * g,
                (
                    P.a23 * F23
                    - P.a13 * F13
                    - P.a37 * F37
                    - P.a34 * F34
                    - P.a35 * F35
                    - P.a43 * F43
                    - P.a53 * F53
                )
                * c4,
                -F34 - F43 - m[4] * g,
                (P.b43 * F43 - P.b34 * F34) * c6,
                -F35 - F53 + F56 - m[6] * g,
                (P.c53 * F53 - P.c35 * F35 - P.c56 * F56) * c8,
                -F56 - m[8] * g,
                -F37 - m[9] * g,
                P.e37 * c11 * F37,
            ]
        )
        # reduced equations: (M_q + m7 a aᵀ) q̈ = f_q + a (f10 − m7 c), p̈10 = a·q̈ + c
        a = np.zeros(10)
        a[2], a[3], a[9] = 1.0, dphi4, dphi11
        curv = (-P.az1 * s4 - P.az2 * c4) * v[3] ** 2 + (P.ez1 * s11 - P.ez2 * c11) * v[10] ** 2
        Mq = np.diag(m[list(Q_INDICES)]) + m[9] * np.outer(a, a)
        rhs = f[list(Q_INDICES)] + a * (f[9] - m[9] * curv)
        return np.concatenate([qd, np.linalg.solve(Mq, rhs)])
