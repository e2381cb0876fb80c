"""The MPC's SQP step as one generated, compiled C function, cached on disk.

:func:`step_function` writes one step of :class:`~controllers.mpc.qp.GaussNewtonSQP`
as one CasADi graph: every stage's linearisation (the SX stage function,
mapped), the elimination of the collocation states (CasADi's sparse QR,
``linsol`` ``"qr"``), the scaled, block-structured QP, its solve by a
``conic`` called from inside the graph, and the update of the iterate.
:class:`CompiledSQP` generates C for it, compiles a shared library with the
system C compiler (:mod:`suspension.codegen.compiler`) and loads it with
``casadi.external``: one call per SQP step, no per-stage Python.

QP solvers (CasADi 3.8.2): the generated code of ``hpipm`` builds and runs
but does not converge on this QP (iteration limit, where the same conic
interpreted converges in about 10 iterations), so it is refused; ``osqp``
(linked from the casadi wheel) and ``qrqp`` (pure CasADi C) generate working
C, but both are far slower than the Python path with HPIPM (OSQP's generated
code sets up and factorises its KKT matrix every call): this backend is
opt-in and experimental.  qpOASES, proxqp and fatrop generate no C.

The library is cached under :func:`cache_dir`, named by the SHA-256 of the
generated C source, the CasADi version, the compiler command and the flags:
the source holds every number of the model, the settings and the scaling,
so a changed model or setting is a new build and the same ones reuse it.
"""

from __future__ import annotations

import hashlib
import os
import time
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

from suspension.codegen.compiler import compile_c, find_compiler

from .qp import GaussNewtonSQP, Iterate, QPFailure, solver_options

#: Environment variable that overrides the cache folder of compiled MPCs.
CACHE_ENV = "TRUCK_SUSPENSION_CACHE"
#: Extra compiler flags of the RTI library (the default CFLAGS add -O2).
RTI_FLAGS = ("-O3",)
#: Builds (compilations) done by this process: a cached construction adds none.
BUILDS = {"count": 0}

_CASADI_DIR = Path(ca.__file__).parent


def cache_dir() -> Path:
    """The folder of compiled MPC libraries.

    ``$TRUCK_SUSPENSION_CACHE`` if set, else ``$XDG_CACHE_HOME/truck-suspension/mpc``,
    else ``~/.cache/truck-suspension/mpc``.
    """
    env = os.environ.get(CACHE_ENV, "").strip()
    if env:
        return Path(env).expanduser()
    base = os.environ.get("XDG_CACHE_HOME", "").strip() or str(Path.home() / ".cache")
    return Path(base).expanduser() / "truck-suspension" / "mpc"


def stage_qp_function(
    sqp: GaussNewtonSQP,
    name: str,
    eliminate,
    symbol: type = ca.MX,
    sparse: bool = False,
    options: dict | None = None,
) -> ca.Function:
    """One stage linearised at (x̃, u, K, r), collocation states eliminated, scaled for the QP.

    ``eliminate(cK, B)`` returns X with cK X = −B (B = [c, cz]): the Newton
    step on the collocation equations, ΔK = k0 + S Δz; ``sparse`` drops the
    structural zeros of the linearisation first.
    """
    p, dm = sqp.problem, sqp.dims
    xt, u = symbol.sym("xt", dm.nxt), symbol.sym("u", dm.nu)
    K, r = symbol.sym("K", dm.nK), symbol.sym("r", 4, dm.d + 1)
    x_ref = symbol.sym("x_next", dm.nxt)
    parts = p.linearisation(xt, u, K, r)
    c, cK, cz, xn, xK, xz, g, gz, H, grad = (ca.sparsify(o) for o in parts) if sparse else parts
    X = eliminate(cK, ca.horzcat(c, cz))
    k0, S = X[:, 0], X[:, 1:]
    sx, sz = ca.DM(sqp.sx), ca.DM(np.r_[sqp.sx, sqp.su])
    A_gap = ca.mtimes(ca.diag(1 / sx), ca.mtimes(xz + ca.mtimes(xK, S), ca.diag(sz)))
    gap = (xn + ca.mtimes(xK, k0) - x_ref) / sx
    outputs = [
        ca.mtimes(ca.diag(sz), ca.mtimes(H, ca.diag(sz))),
        grad,
        A_gap,
        gap,
        g,
        ca.mtimes(gz, ca.diag(sz)),
        k0,
        S,
    ]
    return ca.Function(
        name,
        [xt, u, K, r, x_ref],
        [ca.densify(o) for o in outputs],
        ["xt", "u", "K", "r", "x_next"],
        ["H", "g", "A_gap", "gap", "lincon", "lincon_z", "k0", "S"],
        options or {},
    )


def _stage_elimination(sqp: GaussNewtonSQP) -> ca.Function:
    """The stage QP with CasADi's sparse QR doing the elimination (MX)."""
    return stage_qp_function(sqp, "mpc_stage_qp", lambda cK, B: -ca.solve(cK, B, "qr"))


def _qp_matrices(sqp: GaussNewtonSQP, H, A_gap, gz) -> tuple[ca.MX, ca.MX]:
    """The QP's Hessian and constraint matrix from the stage blocks, in HPIPM's pattern."""
    dm = sqp.dims
    N, nxt, nz, ng = dm.N, dm.nxt, dm.nz, dm.ng
    sx = sqp.sx
    P = ca.DM(sx[:, None] * sqp.problem.terminal_cost * sx[None, :])
    hs = ca.horzsplit(H, nz)
    Hqp = ca.diagcat(*hs, P)
    minus_i = ca.MX(-ca.DM.eye(nxt))
    n_w = N * nz + nxt
    rows = []
    for k in range(N):
        blk = ca.vertcat(A_gap[:, k * nz : (k + 1) * nz], gz[:, k * nz : (k + 1) * nz])
        nxt_blk = ca.vertcat(minus_i, ca.MX(ng, nxt))
        right = n_w - (k + 1) * nz - nxt
        rows.append(ca.horzcat(ca.MX(nxt + ng, k * nz), blk, nxt_blk, ca.MX(nxt + ng, right)))
    return Hqp, ca.vertcat(*rows)


def qp_data(sqp: GaussNewtonSQP, stage: ca.Function, W: ca.MX, K: ca.MX, R: ca.MX) -> dict:
    """The scaled, block-structured QP of one SQP step at (W, K, R), as MX.

    ``stage`` is a stage function like :func:`_stage_elimination`'s, mapped
    here over the horizon.  Returns the ``conic`` inputs h, g, a, lba, uba,
    lbx, ubx and the elimination k0, S (ΔK = k0 + S Δz, stages as columns).
    """
    dm = sqp.dims
    N, nxt, nz = dm.N, dm.nxt, dm.nz
    Ws = ca.reshape(W[: N * nz], nz, N)
    Xs, Us = Ws[:nxt, :], Ws[nxt:, :]
    X_next = ca.horzcat(Xs[:, 1:], W[N * nz :])
    H, g, A_gap, gap, lincon, gz, k0, S = stage.map(N, "serial")(Xs, Us, K, R, X_next)
    Hqp, Aqp = _qp_matrices(sqp, H, A_gap, gz)
    sw = ca.DM(np.r_[np.tile(np.r_[sqp.sx, sqp.su], N), sqp.sx])
    P = ca.DM(sqp.problem.terminal_cost)
    gval = ca.vec(ca.vertcat(gap, lincon))
    return {
        "h": Hqp,
        "g": sw * ca.vertcat(ca.vec(g), ca.mtimes(P, W[N * nz :])),
        "a": Aqp,
        "lba": sqp.lba - gval,
        "uba": sqp.uba - gval,
        "lbx": ca.vertcat(ca.DM.zeros(nxt), ((ca.DM(sqp.lbw) - W) / sw)[nxt:]),
        "ubx": ca.vertcat(ca.DM.zeros(nxt), ((ca.DM(sqp.ubw) - W) / sw)[nxt:]),
        "k0": k0,
        "S": S,
    }


def iterate_update(sqp: GaussNewtonSQP, W: ca.MX, K: ca.MX, x: ca.MX, k0, S) -> list[ca.MX]:
    """(W_next, K_next, largest scaled step) from the QP's scaled step ``x``."""
    dm = sqp.dims
    N, nz = dm.N, dm.nz
    sw = ca.DM(np.r_[np.tile(np.r_[sqp.sx, sqp.su], N), sqp.sx])
    step = sw * x
    dZ = ca.reshape(step[: N * nz], nz, N)
    dK = ca.horzcat(*[ca.mtimes(S[:, k * nz : (k + 1) * nz], dZ[:, k]) for k in range(N)])
    return [W + step, K + k0 + dK, ca.mmax(ca.fabs(x))]


def step_function(sqp: GaussNewtonSQP, error_on_fail: bool = True) -> ca.Function:
    """``mpc_step(W, K, R) -> (W_next, K_next, step, lam_x, lam_a, qp_cost)``.

    One Gauss–Newton step of ``sqp`` from W, K (stages as the columns of K)
    with road ``R``; ``step`` is the largest scaled step.  A failed QP makes
    the call raise (``error_on_fail``).
    """
    dm, st = sqp.dims, sqp.settings
    N, nz, nK, d = dm.N, dm.nz, dm.nK, dm.d
    W, K = ca.MX.sym("W", N * nz + dm.nxt), ca.MX.sym("K", nK, N)
    R = ca.MX.sym("R", 4, N * (d + 1))
    data = qp_data(sqp, _stage_elimination(sqp), W, K, R)
    opts = {**solver_options(dm, st), "error_on_fail": error_on_fail}
    sparsity = {"h": data["h"].sparsity(), "a": data["a"].sparsity()}
    qp = ca.conic("mpc_qp", st.qp_solver, sparsity, opts)
    sol = qp(**{k: data[k] for k in ("h", "g", "a", "lba", "uba", "lbx", "ubx")})
    # every QP output is an output: the generated conic writes them all (a null
    # pointer for an unused one crashes HPIPM's)
    outputs = [
        *iterate_update(sqp, W, K, sol["x"], data["k0"], data["S"]),
        sol["lam_x"],
        sol["lam_a"],
        sol["cost"],
    ]
    names = ["W_next", "K_next", "step", "lam_x", "lam_a", "qp_cost"]
    return ca.Function("mpc_step", [W, K, R], outputs, ["W", "K", "R"], names)


def link_flags(qp_solver: str) -> list[str]:
    """Include and link flags for the QP solver's library in the casadi wheel."""
    libs = {"hpipm": ["-lhpipm", "-lblasfeo"], "osqp": ["-losqp"], "qrqp": []}[qp_solver]
    return [
        "-Wl,--no-as-needed",
        f"-L{_CASADI_DIR}",
        f"-Wl,-rpath,{_CASADI_DIR}",
        *libs,
        *RTI_FLAGS,
        "-Wno-unused-variable",
        "-Wno-unused-but-set-variable",
    ]


@dataclass(frozen=True)
class BuildInfo:
    """How the compiled RTI library came to be.

    Attributes
    ----------
    path : Path
        The shared library.
    cached : bool
        True if it was found in the cache (no compilation in this construction).
    build_s : float
        Seconds to generate the C and compile it (0 when cached: see ``codegen_s``).
    codegen_s : float
        Seconds to build the graph and generate its C (every construction).
    """

    path: Path
    cached: bool
    build_s: float
    codegen_s: float


def build_library(
    functions: list[ca.Function], stem: str, flags: list[str], directory: Path | None = None
) -> BuildInfo:
    """Generate C for ``functions``, compile it into a cached shared library; how it went.

    The library is ``{stem}_{key}.so`` under ``directory`` (default
    :func:`cache_dir`), ``key`` the SHA-256 of the source, CasADi's version,
    the compiler and ``flags``: an existing one is reused, not rebuilt.

    Raises
    ------
    CompilerNotFound
        Without a C compiler (the caller falls back to the Python path).
    CompilationFailed
        When the compiler refuses the generated source.
    """
    compiler = find_compiler()
    tic = time.perf_counter()
    gen = ca.CodeGenerator(f"{stem}_src.c", {"with_header": False})
    for f in functions:
        gen.add(f)
    source = gen.dump()
    key_text = "\n".join([source, ca.__version__, " ".join(compiler), *flags])
    key = hashlib.sha256(key_text.encode()).hexdigest()[:20]
    folder = Path(directory) if directory is not None else cache_dir()
    folder.mkdir(parents=True, exist_ok=True)
    library = folder / f"{stem}_{key}.so"
    codegen_s = time.perf_counter() - tic
    cached = library.exists()
    if not cached:
        partial_stem = f"{stem}_{key}.{os.getpid()}"
        c_file, partial = folder / f"{partial_stem}.c", folder / f"{partial_stem}.so"
        c_file.write_text(source)
        try:
            compile_c(
                [c_file],
                partial,
                shared=True,
                include_dirs=[_CASADI_DIR / "include"],
                extra_flags=flags,
            )
            os.replace(partial, library)  # atomic: a concurrent build never sees half a file
        finally:
            c_file.unlink(missing_ok=True)
            partial.unlink(missing_ok=True)
        BUILDS["count"] += 1
    build_s = 0.0 if cached else time.perf_counter() - tic
    return BuildInfo(library, cached, build_s, codegen_s)


def build(sqp: GaussNewtonSQP, directory: Path | None = None) -> tuple[ca.Function, BuildInfo]:
    """The compiled ``mpc_step`` of ``sqp`` (from the cache if built before) and how.

    Raises
    ------
    CompilerNotFound, CompilationFailed
        See :func:`build_library`.
    """
    flags = link_flags(sqp.settings.qp_solver)
    info = build_library([step_function(sqp)], "mpc_step", flags, directory)
    return ca.external("mpc_step", str(info.path)), info


class CompiledSQP:
    """The SQP of :class:`GaussNewtonSQP` with every step one call of compiled C.

    Same interface as :meth:`GaussNewtonSQP.solve`; ``info`` says how the
    library was obtained.
    """

    def __init__(self, sqp: GaussNewtonSQP, directory: Path | None = None) -> None:
        self.settings, self.dims = sqp.settings, sqp.dims
        self.function, self.info = build(sqp, directory)

    def solve(self, it: Iterate, R: np.ndarray) -> int:
        """SQP steps from ``it`` (updated in place); see :meth:`GaussNewtonSQP.solve`."""
        st = self.settings
        iters = 1 if st.mode == "rti" else st.max_iter
        for i in range(iters):
            try:
                W, K, step, *_ = self.function(it.W, it.K.T, R)
            except RuntimeError:
                raise QPFailure(f"QP solver {st.qp_solver} (compiled): failed") from None
            W, K = np.asarray(W).ravel(), np.asarray(K).T
            if not (np.all(np.isfinite(W)) and np.all(np.isfinite(K))):
                raise QPFailure(f"QP solver {st.qp_solver} (compiled): step not finite")
            it.W, it.K = W, K
            if float(step) < st.tol:
                return i + 1
        return iters
