"""The plant of a model as self-contained C for a hardware-in-the-loop rig (``fopid export plant``).

CasADi C for the forward dynamics and one RK4 substep of the model (the same SX graphs
as the model's generated folder, :mod:`fopid.derive.chain_kernels`) and a small wrapper,
``<prefix>plant_step(x, u, period, substeps, x_next)``. The parameters are either a
constant vector passed to the CasADi functions, or, with ``bake``, substituted into the
graphs before code generation: CasADi folds every constant sub-expression, so the baked
forward dynamics has no parameter input and fewer operations.

Run by the runtime in a separate process (``python -m fopid.derive --export-plant``): the
runtime never imports this stage.
"""
from __future__ import annotations

import tempfile
from pathlib import Path

import casadi as ca

from .codegen import _silence_unused, render


def plant_files(model_path: Path, params: list[float], prefix: str, bake: bool) -> dict[str, bytes]:
    from .chain import ChainModel
    from .chain_kernels import ChainKernels
    from .manipulator_kernels import rk4
    from .model_file import load

    model = ChainModel(load(model_path))
    ck = ChainKernels(model)
    n, npar = model.n, int(ck.p.numel())
    if len(params) != npar:
        raise ValueError(f"params: expected {npar} values (the model's parameter vector), got {len(params)}")
    qdd = ck.forward(ck.gain * ck.U)
    xs = ca.SX.sym("x", 2 * n)
    h = ca.SX.sym("h")
    qdd_x = ca.substitute(qdd, ca.vertcat(ck.Q, ck.QD), xs)
    f = ca.Function("f", [xs, ck.U, ck.p], [ca.vertcat(xs[n:], qdd_x)])
    x_next = rk4(lambda z: f(z, ck.U, ck.p), xs, h)
    pv = ca.DM(params)
    if bake:  # constants folded by CasADi as the graphs are rebuilt
        qdd, x_next = ca.substitute(qdd, ck.p, pv), ca.substitute(x_next, ck.p, pv)
        fd_in, st_in = [ck.Q, ck.QD, ck.U], [xs, ck.U, h]
        fd_names, st_names = ["q", "qd", "u"], ["x", "u", "h"]
    else:
        fd_in, st_in = [ck.Q, ck.QD, ck.U, ck.p], [xs, ck.U, ck.p, h]
        fd_names, st_names = ["q", "qd", "u", "p"], ["x", "u", "p", "h"]
    fd = ca.Function(f"{prefix}plant_cs_forward_dynamics", fd_in, [qdd], fd_names, ["qdd"])
    st = ca.Function(f"{prefix}plant_cs_rk4_substep", st_in, [x_next], st_names, ["x_next"])
    opts = {"with_header": True, "casadi_real": "double", "casadi_int": "long long int", "prefix": f"{prefix}plant_"}
    with tempfile.TemporaryDirectory() as tmp:
        cg = ca.CodeGenerator(f"{prefix}plant_casadi", opts)
        cg.add(fd)
        cg.add(st)
        cg.generate(tmp + "/")
        c_src = (Path(tmp) / f"{prefix}plant_casadi.c").read_text()
        h_src = (Path(tmp) / f"{prefix}plant_casadi.h").read_text()
    work = {k: max(1, max(getattr(fn, f"sz_{k}")() for fn in (fd, st))) for k in ("arg", "res", "iw", "w")}
    ctx = dict(P=prefix, PU=prefix.upper(), n=n, nx=2 * n, npar=npar, bake=bake, model=model.desc.name,
               params=[repr(float(v)) for v in params], names=[r["name"] for r in _param_rows(model)],
               work=work, casadi_version=ca.__version__)
    return {f"{prefix}plant_casadi.c": _silence_unused(c_src).encode(), f"{prefix}plant_casadi.h": h_src.encode(),
            f"{prefix}plant.h": render("export_plant.h.j2", **ctx), f"{prefix}plant.c": render("export_plant.c.j2", **ctx)}


def _param_rows(model):
    from .chain_kernels import parameter_table

    return parameter_table(model)
