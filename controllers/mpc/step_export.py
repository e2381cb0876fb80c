"""The MPC's compiled RTI step out of the toolkit: its C, with a documented interface.

:func:`export_mpc_step` writes the step the compiled MPC calls every sample
(:func:`~controllers.mpc.compiled_step.step_function`: one Gauss–Newton SQP
step of the collocation OCP with its QP solved by HPIPM) as CasADi's C,
``mpc_step.c`` and ``mpc_step.h``, beside ``mpc_step_layout.h`` — the sizes and
offsets of its one input and one output, and what each block is — and
``BUILD.txt``, the command that builds it against the HPIPM and BLASFEO
libraries of the casadi wheel.  What the toolkit does around the step (the
EKF, the warm start, the road preview at the collocation points, the
fallback) stays the caller's: the layout file says what goes in.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import casadi as ca

from controllers.mpc.c_library import _CASADI_DIR, link_flags, with_hpipm_defaults
from controllers.mpc.compiled_step import step_function
from controllers.mpc.controller import MPC
from controllers.mpc.sqp_step import GaussNewtonSQP
from suspension.output_files import check_output_file, check_output_folder, whole_file

#: The files :func:`export_mpc_step` writes.
FILES = ("mpc_step.c", "mpc_step.h", "mpc_step_layout.h", "BUILD.txt")


def export_mpc_step(controller: MPC, folder: str | Path) -> Path:
    """Write ``controller``'s RTI step as C into ``folder``; returns the layout header's path.

    Raises
    ------
    TypeError
        For a controller that is no MPC.
    ValueError
        For an MPC whose QP solver generates no C (only HPIPM's does here).
    """
    if not isinstance(controller, MPC):
        raise TypeError(
            "controller must be an MPC (make_controller('mpc', ...)), got "
            f"{type(controller).__name__}"
        )
    settings = controller.problem.settings
    if settings.qp_solver != "hpipm":
        raise ValueError(
            f"the MPC's QP solver is {settings.qp_solver!r}: only 'hpipm' is exported as C"
        )
    folder = check_output_folder(folder, "the MPC folder")
    folder.mkdir(parents=True, exist_ok=True)
    for name in FILES:
        check_output_file(folder / name, "the MPC folder")
    fn = step_function(GaussNewtonSQP(controller.problem))
    with tempfile.TemporaryDirectory() as tmp:
        gen = ca.CodeGenerator("mpc_step.c", {"with_header": True})
        gen.add(fn)
        gen.generate(tmp + "/")
        source = with_hpipm_defaults((Path(tmp) / "mpc_step.c").read_text())
        header = (Path(tmp) / "mpc_step.h").read_text()
    flags = " ".join(link_flags(settings.qp_solver, "-O2"))
    build = (
        "Build a shared library of the step (Linux, gcc or clang), against the HPIPM and\n"
        "BLASFEO of the casadi wheel the toolkit was installed with:\n\n"
        f"  cc -shared -fPIC -std=c99 -I{_CASADI_DIR / 'include'} mpc_step.c -o libmpc_step.so "
        f"{flags}\n\n"
        "Or compile mpc_step.c into your own program with the same -L/-l flags.\n"
        "The interface is CasADi's (mpc_step.h): mpc_step(arg, res, iw, w, mem) with\n"
        "mpc_step_work() giving the sizes of iw and w; see mpc_step_layout.h for what\n"
        "arg[0] and res[0] hold.\n"
    )
    texts = {
        "mpc_step.c": source,
        "mpc_step.h": header,
        "mpc_step_layout.h": _layout(controller, fn),
        "BUILD.txt": build,
    }
    for name, text in texts.items():
        with whole_file(folder / name) as partial:
            partial.write_text(text, encoding="utf-8")
    return folder / "mpc_step_layout.h"


def _layout(controller: MPC, fn: ca.Function) -> str:
    """``mpc_step_layout.h``: the sizes, offsets and meaning of the step's input and output."""
    dm, st = controller.problem.dims, controller.problem.settings
    n_w = dm.N * dm.nz + dm.nxt
    n_k = dm.nK * dm.N
    n_r = 4 * dm.N * (dm.d + 1)
    assert fn.nnz_in(0) == n_w + n_k + n_r and fn.nnz_out(0) == n_w + n_k + 1
    scale = st.weights.force_scale
    tau = ", ".join(repr(float(x)) for x in controller.problem.tau)
    from suspension.analysis.linearization import state_names

    names = state_names(controller.model)
    states = ", ".join(names[:10]) + ",\n *              " + ", ".join(names[10:])
    first = (
        "\n * The QP is solved first without its inequalities (one Riccati pass); where that"
        "\n * solution satisfies them all it is kept, else the whole QP is solved."
        if st.equality_first
        else ""
    )
    return f"""/* mpc_step_layout.h: what mpc_step (mpc_step.h) reads and writes, for the MPC
 * {controller.name!r} of the truck-suspension toolkit: horizon {dm.N} samples of
 * {controller.sample_time:g} s, {dm.d} Radau collocation points per sample.
 *
 * One call is one Gauss-Newton SQP step (the real-time iteration): the QP of the
 * collocation OCP linearised at the iterate, solved by HPIPM, and the iterate moved by
 * its step.{first}
 * It returns nonzero if the QP fails.
 *
 * arg[0], v (MPC_NV doubles) = [ W ; K ; R ]:
 *   W (MPC_NW): the iterate, stage by stage: for k = 0..N-1 the stage vector
 *       z_k = [ xt_k (MPC_NXT) ; u_k (MPC_NU) ], then xt_N.
 *       xt = [ x (MPC_NX: the truck's states {states},
 *              then the W_k filter's) ; the previous command (MPC_NA) ;
 *              the actuator forces (MPC_NF, with an actuator lag) ], forces / MPC_FORCE_SCALE;
 *       u = [ the commands (MPC_NA) / MPC_FORCE_SCALE ; two travel slacks ].
 *       Before the call set xt_0 to the present (estimated) stage state; warm start the
 *       rest from the previous solution shifted by one stage.
 *   K (MPC_NK): the collocation states, MPC_NX x MPC_D per stage, stage after stage.
 *   R (MPC_NR): the road at every collocation time, (u_rear, u_front, u_rear_dot,
 *       u_front_dot) at t + MPC_TS (k + mpc_tau[j]) for j = 0..D of each stage k, in
 *       order (t: the time the command acts): the preview.
 * res[0], next (MPC_NNEXT doubles) = [ W_next ; K_next ; step ]: the new iterate and the
 *   largest scaled step.  The command to apply: W_next[MPC_NXT .. MPC_NXT + MPC_NA - 1]
 *   times MPC_FORCE_SCALE (N), meant to act MPC_LATENCY s after the measurement.
 * res[1]: one double, unused.
 * res[2]: one double, 1 if the QP without its inequalities gave the step, else 0.
 */
#ifndef MPC_STEP_LAYOUT_H
#define MPC_STEP_LAYOUT_H
#define MPC_N {dm.N}
#define MPC_D {dm.d}
#define MPC_NX {dm.nx}
#define MPC_NA {dm.na}
#define MPC_NF {dm.nf}
#define MPC_NXT {dm.nxt}
#define MPC_NU {dm.nu}
#define MPC_NZ {dm.nz}
#define MPC_NW {n_w}
#define MPC_NK {n_k}
#define MPC_NR {n_r}
#define MPC_NV {n_w + n_k + n_r}
#define MPC_NNEXT {n_w + n_k + 1}
#define MPC_TS {controller.sample_time!r}
#define MPC_LATENCY {controller.latency!r}
#define MPC_FORCE_SCALE {scale!r}
static const double mpc_tau[MPC_D + 1] = {{{tau}}};
#endif
"""
