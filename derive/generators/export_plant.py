"""The plant of a model as self-contained C for a hardware-in-the-loop rig (``fopid export plant``).

CasADi C for the forward dynamics and one RK4 substep of the model (the same SX graphs
as the model's generated folder, :mod:`fopid.derive.generators.chain`) and a small wrapper,
``<prefix>plant_step(x, u, period, substeps, x_next)``. The parameters are either a
constant vector passed to the CasADi functions, or, with ``bake``, substituted into the
graphs before code generation: CasADi folds every constant sub-expression, so the baked
forward dynamics has no parameter input and fewer operations.

Run by the runtime in a separate process (``python -m fopid.derive --export-plant``): the
runtime never imports this stage.
"""
from __future__ import annotations

import math
import tempfile
from pathlib import Path

import casadi as ca

from ..codegen import cprefix, silence_unused
from ..symbolic.chain import ChainModel
from .chain import ChainKernels, parameter_table
from .description import Module

__all__ = ["MODULE", "plant_files"]


def plant_files(model: ChainModel, params: list[float], prefix: str, bake: bool,
                friction: list[float] | None = None) -> dict[str, bytes]:
    """The plant's files, named ``<prefix>plant*`` (see the module's docstring); ``friction``: the
    vector fr of the model's plant step with friction (4 n values: F_c, F_s, v_s, b_v per joint;
    docs/friction.md), None or all zero for none. A ValueError names a bad ``params`` or ``friction``
    entry or ``prefix``."""
    return MODULE.files(model, params, prefix, bake, friction, model=prefix)


def _files(model: ChainModel, params: list[float], prefix: str, bake: bool,
           friction: list[float] | None = None) -> dict[str, bytes]:
    ck = ChainKernels(model)
    n, npar = model.n, int(ck.p.numel())
    if friction is not None:
        if not isinstance(friction, list) or len(friction) != 4 * n:
            raise ValueError(f"friction: expected {4 * n} values (F_c, F_s, v_s, b_v per joint), got "
                             f"{len(friction) if isinstance(friction, list) else type(friction).__name__}")
        for i, v in enumerate(friction):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0 \
                    or (2 * n <= i < 3 * n and v <= 0):
                raise ValueError(f"friction[{i}]: {v!r:.40} is out of range (finite, >= 0; v_s > 0)")
        if not any(friction[k] for k in list(range(2 * n)) + list(range(3 * n, 4 * n))):
            friction = None
    if not isinstance(params, list) or len(params) != npar:
        raise ValueError(f"params: expected {npar} values (the model's parameter vector), got "
                         f"{len(params) if isinstance(params, list) else type(params).__name__}")
    for i, v in enumerate(params):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ValueError(f"params[{i}]: {v!r:.40} is not a finite number")
    cprefix(prefix)
    # the model's own kernels: the same graphs as its generated folder
    kernels = {k.name: k for k in ck.kernels()}
    out = {}
    names = ("forward_dynamics", "rk4_substep") + (("state_derivative", "friction_dynamics") if friction else ())
    for name in names:
        k = kernels[name]
        ins = [(n_, x) for n_, x in k.inputs if not (bake and n_ == "p")]
        exprs = [expr for _, expr in k.outputs]
        if bake:  # constants folded by CasADi as the graph is rebuilt
            exprs = [ca.substitute(expr, ck.p, ca.DM(params)) for expr in exprs]
        out[name] = ca.Function(f"{prefix}plant_cs_{name}", [x for _, x in ins], exprs, [n_ for n_, _ in ins],
                                [n_ for n_, _ in k.outputs])
    fd, st = out["forward_dynamics"], out["rk4_substep"]
    fns = [out[k] for k in names]
    opts = {"with_header": True, "casadi_real": "double", "casadi_int": "long long int", "prefix": f"{prefix}plant_"}
    with tempfile.TemporaryDirectory() as tmp:
        cg = ca.CodeGenerator(f"{prefix}plant_casadi", opts)
        for fn in fns:
            cg.add(fn)
        cg.generate(tmp + "/")
        c_src = (Path(tmp) / f"{prefix}plant_casadi.c").read_text()
        h_src = (Path(tmp) / f"{prefix}plant_casadi.h").read_text()
    work = {k: max(1, max(getattr(fn, f"sz_{k}")() for fn in fns)) for k in ("arg", "res", "iw", "w")}
    ctx = dict(P=prefix, PU=prefix.upper(), n=n, nx=2 * n, npar=npar, bake=bake, model=model.desc.name,
               params=[float(v) for v in params], names=[r["name"] for r in parameter_table(model)],
               work=work, casadi_version=ca.__version__, friction=[float(v) for v in friction] if friction else None)
    if friction:  # the model's friction logic (its generated plant step's template) around the export's kernels
        ctx["friction_c"] = MODULE.render("module/plant_step.c.j2", module=prefix + "plant", nx=2 * n, nj=n, suffix="",
                                          friction=True, friction_only=True, kernel_prefix=f"{prefix}plant_k_",
                                          storage="static ").decode()
    return {f"{prefix}plant_casadi.c": silence_unused(c_src).encode(), f"{prefix}plant_casadi.h": h_src.encode(),
            f"{prefix}plant.h": MODULE.render("export_plant/export_plant.h.j2", **ctx),
            f"{prefix}plant.c": MODULE.render("export_plant/export_plant.c.j2", **ctx)}


#: The description of the export's plant (not a module of ``generated/``: written into the export's
#: folder, its names prefixed by the export's C prefix).
MODULE = Module(name="{prefix}plant",
                summary="The plant of a model as self-contained C for a hardware-in-the-loop rig (fopid export plant).",
                templates={"export_plant/export_plant.h.j2": "{module}.h", "export_plant/export_plant.c.j2": "{module}.c",
                           "module/plant_step.c.j2": "{module}.c"},
                build=_files)

