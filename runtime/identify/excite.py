"""Excitation experiments for identification: an optimized joint trajectory and a run of it.

**Trajectory** (Swevers, Ganseman, Tukel, De Schutter & Van Brussel, "Optimal robot excitation and
identification", IEEE Trans. Robotics and Automation 13(5), 1997): per joint a finite Fourier
series of base frequency f0 and L harmonics,

    q_j(t) = q_j0 + sum_l a_jl/(w l) sin(w l t) - b_jl/(w l) cos(w l t),  w = 2 pi f0,

periodic in 1/f0, made to start and end at rest at the start pose (qd(0) = 0: sum_l a_jl = 0;
qdd(0) = 0: sum_l l b_jl = 0; q(0) = q_start fixes q_j0), so the free coefficients are a_jl, b_jl
for l >= 2. They minimize log cond(A) -- A the regressor of the requested parameters
(:mod:`fopid.runtime.identify.model`) on a grid over one period, columns normalized, restricted
to its structurally independent columns (those the model's structure can separate at all:
pivoted QR at random states) -- subject to, on the grid, |q - q_start| <= the joint range,
|qd| <= the velocity limit and |u_ff| <= the voltage limit (u_ff the model's inverse dynamics),
and every joint moving at least :data:`MIN_MOTION` of its range (smooth peaks: log-sum-exp),
by SLSQP (scipy.optimize.minimize) from a seeded random start within the limits, at most
``max_iterations`` iterations; the result is scaled into the limits if the optimizer stops
outside them, then each joint's amplitude up to the limits as far as the condition number grows
by at most 10 % (the amplitude sets the signal-to-noise ratio, which the normalized condition
number does not see: it is blind to a joint that barely moves).

**Run** (``fopid excite``): the config's schema has constant references only and the batch
kernel's loop runs them in C, so a trajectory reference would change the kernel, the C runtime
and every consumer of a config. The excitation is therefore its own experiment, run here in
Python over the same generated pieces (servo I/O, controller, plant step): the feed-forward
u_ff(t) = Y phi of the model's values (what the user believes; evaluated half a period ahead for
the ZOH, one more with the rig's one-sample delay) plus the generated PD of the tracking error
(the arms that gravity makes unstable would drift away under feed-forward alone, on a real rig
too), after half a second of holding the start pose that is not logged (the log starts from a
settled hold, as a recording on a real rig would). ``excitation.toml`` is a fopid config (its [experiment], [plant] -- the rig --, [io] and
[controller] tables, validated by the same schema) plus an [excitation] table; ``data.csv`` is
the log in the identification format.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.linalg import qr
from scipy.optimize import minimize

from .model import classify, load_regressor, select

__all__ = ["MAX_HARMONICS", "GRID_POINTS", "MAX_ITERATIONS", "MIN_MOTION", "STRUCTURAL_RTOL",
           "Fourier", "ExcitationDesign", "design_excitation", "trajectory_rows",
           "excitation_config", "with_sweep", "EXCITATION_KEYS", "ExcitationRun", "read_excitation", "PREROLL_S",
           "run_excitation"]

#: Limits of a design: harmonics, grid points per period, iterations.
MAX_HARMONICS = 20
GRID_POINTS = 200
MAX_ITERATIONS = 1000
#: Every joint moves at least this fraction of its range (a constraint of the design: the normalized
#: condition number alone would accept a joint that barely moves, whose columns are then all noise).
MIN_MOTION = 0.5
#: Columns that are structurally dependent at random states (relative singular value below this).
STRUCTURAL_RTOL = 1e-9


@dataclass
class Fourier:
    """q(t) of the module docstring; ``a``, ``b``: (n, L) with the rest conditions satisfied."""

    f0: float
    a: np.ndarray
    b: np.ndarray
    q_start: np.ndarray

    @property
    def w(self) -> float:
        return 2 * math.pi * self.f0

    @classmethod
    def from_free(cls, f0, free: np.ndarray, q_start, n: int, L: int) -> "Fourier":
        x = np.asarray(free, float).reshape(n, 2, L - 1)
        a = np.empty((n, L))
        b = np.empty((n, L))
        a[:, 1:], b[:, 1:] = x[:, 0], x[:, 1]
        a[:, 0] = -a[:, 1:].sum(axis=1)
        b[:, 0] = -(np.arange(2, L + 1) * b[:, 1:]).sum(axis=1)
        return cls(f0, a, b, np.asarray(q_start, float))

    def evaluate(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        t = np.atleast_1d(np.asarray(t, float))
        L = self.a.shape[1]
        lw = self.w * np.arange(1, L + 1)
        s, c = np.sin(np.outer(t, lw)), np.cos(np.outer(t, lw))
        q0 = self.q_start + (self.b / lw).sum(axis=1)
        q = q0 + s @ (self.a / lw).T - c @ (self.b / lw).T
        qd = c @ self.a.T + s @ self.b.T
        qdd = -s @ (self.a * lw).T + c @ (self.b * lw).T
        return q, qd, qdd


@dataclass
class ExcitationDesign:
    fourier: Fourier
    names: list[str]
    columns: list[str]
    dependent: list[str]
    condition_number: float
    start_condition_number: float
    iterations: int
    message: str
    limits: dict
    peaks: dict


def _structural_columns(reg, sel, p, n, rng) -> tuple[list[int], list[str]]:
    """Independent columns of the grouped regressor at 50 random states (structure, not data)."""
    q = rng.uniform(-math.pi, math.pi, (50, n))
    qd = rng.uniform(-2, 2, (50, n))
    qdd = rng.uniform(-10, 10, (50, n))
    A = (reg.regressor_rows(q, qd, qdd, p) @ sel.combine).reshape(-1, len(sel.groups))
    norms = np.linalg.norm(A, axis=0)
    keep0 = [g for g in range(A.shape[1]) if norms[g] > 0]
    An = A[:, keep0] / norms[keep0]
    _, R, piv = qr(An, mode="economic", pivoting=True)
    d = np.abs(np.diag(R))
    rank = int(np.sum(d > STRUCTURAL_RTOL * d[0])) if d.size else 0
    ind = sorted(keep0[i] for i in piv[:rank])
    dep = [sel.labels[g] for g in range(A.shape[1]) if g not in ind]
    return ind, dep


def design_excitation(model, names: list[str] | None = None, f0: float = 0.125, harmonics: int = 5,
                      q_start=None, q_range=1.0, v_max=2.0, u_max=8.0, seed: int = 1,
                      max_iterations: int = 100, joint_limits=None, progress=None) -> ExcitationDesign:
    """The optimized Fourier excitation of the module docstring for ``names``.

    Parameters
    ----------
    model : str, Path or module
        The model (:func:`~fopid.runtime.sim.models.load_model`).
    names : list of str, optional
        The parameters to excite (default: every column of the regressor).
    f0 : float
        The base frequency [Hz].
    harmonics : int
        Harmonics per joint.
    q_start : array_like, optional
        The start pose q0 [rad] (default 0).
    q_range : float or array_like
        Largest |q - q0| [rad], one or one per joint.
    v_max : float or array_like
        Largest |qd| [rad/s].
    u_max : float or array_like
        Largest feed-forward |u| [V].
    seed : int
        The seed of the optimizer's start.
    max_iterations : int
        Optimizer iterations, at most.
    joint_limits : list of (float, float), optional
        (low, high) per joint [rad] (default +-pi, the config's), which q0 +- range must respect.
    progress : callable, optional
        Called with progress messages.

    Returns
    -------
    ExcitationDesign
        The Fourier coefficients, the identifiable columns and the condition number.

    Raises
    ------
    ValueError
        An option out of range, named.
    """
    n = model.n_joints
    reg = load_regressor(model)
    if not (isinstance(harmonics, int) and 2 <= harmonics <= MAX_HARMONICS):
        raise ValueError(f"--harmonics: {harmonics!r} is out of range; allowed: integer 2 .. {MAX_HARMONICS}")
    if not (math.isfinite(f0) and 1e-3 <= f0 <= 10.0):
        raise ValueError(f"--f0: {f0!r} Hz is out of range; allowed: 0.001 .. 10 Hz")
    if not (isinstance(max_iterations, int) and 1 <= max_iterations <= MAX_ITERATIONS):
        raise ValueError(f"--iterations: {max_iterations!r} is out of range; allowed: integer 1 .. {MAX_ITERATIONS}")
    per = lambda v, opt: _per_joint(v, n, opt)  # noqa: E731
    q_range, v_max, u_max = per(q_range, "--range"), per(v_max, "--v-max"), per(u_max, "--u-max")
    q_start = np.zeros(n) if q_start is None else per(q_start, "--q0")
    for opt, v in (("--range", q_range), ("--v-max", v_max), ("--u-max", u_max)):
        if not np.all((v > 0) & np.isfinite(v)):
            raise ValueError(f"{opt}: {v.tolist()} is out of range; allowed: > 0 per joint")
    lo_lim, hi_lim = (np.array(b, float) for b in zip(*(joint_limits or [(-math.pi, math.pi)] * n)))
    out = np.flatnonzero((q_start - q_range <= lo_lim) | (q_start + q_range >= hi_lim))
    if out.size:
        j = int(out[0])
        raise ValueError(f"--range: joint {j + 1} would move over [{q_start[j] - q_range[j]:g}, "
                         f"{q_start[j] + q_range[j]:g}] rad; allowed: inside its limits [{lo_lim[j]:g}, {hi_lim[j]:g}] "
                         "rad (the run stops at a limit): lower --range or move --q0")
    if names is None:
        lin = [k for k in reg.LINEAR if any(k in e for _, e in reg.COLUMNS)]
    else:
        from .model_friction import split_names

        _, fric = split_names(list(names), n)
        if fric:
            raise ValueError(f"--params: {', '.join(f[0] for f in fric)}: the friction columns (sign(qd), qd) are "
                             "not designed by the regressor's condition number; give --velocity-sweep V1,V2,... "
                             "(constant-velocity sweeps after the Fourier periods) for them")
        lin, oe = classify(model, reg, names)
        if oe:
            raise ValueError(f"--params: {', '.join(oe)} do not enter the regressor linearly; an excitation "
                             "for them is not designed by the regressor's condition number")
    values = dict(model.DEFAULTS)
    p = model.parameters()
    sel = select(reg, values, lin)
    rng = np.random.default_rng(seed)
    cols, dep = _structural_columns(reg, sel, p, n, rng)
    if not cols:
        raise ValueError(f"--params: {', '.join(lin)} leave no column of the regressor")
    L = harmonics
    t_grid = np.arange(GRID_POINTS) / (GRID_POINTS * f0)
    w = 2 * math.pi * f0
    nfree = n * 2 * (L - 1)

    phi_all = reg.monomials(p)
    # q, qd on the grid are linear in the free coefficients: their maps, once
    basis = np.eye(nfree)
    q_s, qd_s, _ = Fourier.from_free(f0, np.zeros(nfree), q_start, n, L).evaluate(t_grid)
    Mq = np.stack([Fourier.from_free(f0, e, q_start, n, L).evaluate(t_grid)[0] - q_s for e in basis], axis=-1)
    Mqd = np.stack([Fourier.from_free(f0, e, q_start, n, L).evaluate(t_grid)[1] - qd_s for e in basis], axis=-1)
    memo = {}

    def rows(x):
        key = x.tobytes()
        if key not in memo:
            memo.clear()
            q, qd, qdd = Fourier.from_free(f0, x, q_start, n, L).evaluate(t_grid)
            Y = reg.regressor_rows(q, qd, qdd, p)
            memo[key] = (q, qd, Y)
        return memo[key]

    def cond_of(x):
        _, _, Y = rows(x)
        A = (Y @ sel.combine[:, cols]).reshape(-1, len(cols))
        nrm = np.linalg.norm(A, axis=0)
        if not np.all(nrm > 0):
            return 1e16
        sv = np.linalg.svd(A / nrm, compute_uv=False)
        return float(sv[0] / sv[-1]) if sv[-1] > 0 else 1e16

    def u_ff(x):
        return rows(x)[2] @ phi_all          # u = Y phi: the model's inverse dynamics

    # per joint and kind one constraint limit - softmax_t |value| (log-sum-exp, sharpness 50/limit: a
    # smooth upper bound of the peak, within 1/50 of the limit), so SLSQP sees 3n constraints, not 3n x grid
    def softmax(v, lim):
        beta = 50.0 / lim
        z = beta * np.abs(v)
        zm = z.max(axis=0)
        return (zm + np.log(np.exp(z - zm).sum(axis=0))) / beta

    def soft_grad(v, lim, M):
        beta = 50.0 / lim
        z = beta * np.abs(v)
        wgt = np.exp(z - z.max(axis=0))
        wgt /= wgt.sum(axis=0)
        return np.einsum("tj,tjk->jk", wgt * np.sign(v), M)

    def kin_constraints(x):
        q, qd = q_s + Mq @ x, qd_s + Mqd @ x
        return np.concatenate([q_range - softmax(q - q_start, q_range), v_max - softmax(qd, v_max)])

    def kin_jacobian(x):
        q, qd = q_s + Mq @ x, qd_s + Mqd @ x
        return -np.vstack([soft_grad(q - q_start, q_range, Mq), soft_grad(qd, v_max, Mqd)])

    def motion_constraints(x):
        q = q_s + Mq @ x
        return softmax(q - q_start, q_range) - MIN_MOTION * q_range

    def motion_jacobian(x):
        q = q_s + Mq @ x
        return soft_grad(q - q_start, q_range, Mq)

    def volt_constraints(x):
        return u_max - softmax(u_ff(x), u_max)

    fine = np.arange(10 * GRID_POINTS) / (10 * GRID_POINTS * f0)

    def feasible(x):
        """The hard limits on a grid 10x finer than the optimizer's."""
        q, qd, qdd = Fourier.from_free(f0, x, q_start, n, L).evaluate(fine)
        u = reg.regressor_rows(q, qd, qdd, p) @ phi_all
        return bool(np.all(np.abs(q - q_start) <= q_range) and np.all(np.abs(qd) <= v_max)
                    and np.all(np.abs(u) <= u_max))

    def traj(x):
        return Fourier.from_free(f0, x, q_start, n, L).evaluate(t_grid)

    # seeded start: random coefficients scaled to half the velocity limit (|qd| <= sum |a| + |b|)
    x0 = rng.uniform(-1, 1, nfree).reshape(n, 2, L - 1)
    for j in range(n):
        x0[j] *= 0.5 * min(v_max[j], q_range[j] * w) / (2 * L)
    x0 = x0.ravel()
    x0 = _scale_into(x0, feasible)
    if x0 is None:
        g = model.inverse_dynamics(q_start, np.zeros(n), np.zeros(n), p)
        raise ValueError(f"--u-max: the start pose alone needs {np.abs(g).max():.3g} V (gravity); allowed "
                         f"limit {u_max.tolist()} V: raise --u-max or choose --q0")
    c_start = cond_of(x0)
    count = [0]

    def objective(x):
        count[0] += 1
        if progress and count[0] % 200 == 0:
            progress(f"excitation design: {count[0]} evaluations, cond {cond_of(x):.4g}")
        return math.log(cond_of(x))

    bound = float(np.max(v_max))
    res = minimize(objective, x0, method="SLSQP", bounds=[(-bound, bound)] * nfree,
                   constraints=[{"type": "ineq", "fun": kin_constraints, "jac": kin_jacobian},
                                {"type": "ineq", "fun": motion_constraints, "jac": motion_jacobian},
                                {"type": "ineq", "fun": volt_constraints}],
                   options={"maxiter": max_iterations, "ftol": 1e-6})
    x = res.x if np.all(np.isfinite(res.x)) else x0
    if not feasible(x):
        xs = _scale_into(x, feasible)
        x = x0 if xs is None else xs
    if cond_of(x) > c_start:
        x = x0
    # the condition number hardly depends on the amplitude; the signal-to-noise ratio does: scale the
    # trajectory up to the limits, as far as the condition number grows by at most 10 %
    # (per joint: the normalized columns do not see that one joint barely moves)
    c_opt = cond_of(x)
    for j in list(range(n)) * 2:
        mask = np.zeros((n, 2, L - 1))
        mask[j] = 1.0
        mask = mask.ravel().astype(bool)
        for s_up in np.geomspace(20.0, 1.0, 31):
            xs = x.copy()
            xs[mask] *= s_up
            if feasible(xs) and cond_of(xs) <= 1.1 * c_opt:
                x = xs
                break
    four = Fourier.from_free(f0, x, q_start, n, L)
    q, qd, _ = traj(x)
    uf = u_ff(x)
    peaks = {"q_dev_rad": np.abs(q - q_start).max(axis=0).tolist(), "qd_rad_s": np.abs(qd).max(axis=0).tolist(),
             "u_ff_v": np.abs(uf).max(axis=0).tolist()}
    return ExcitationDesign(four, lin, [sel.labels[g] for g in cols], dep, cond_of(x), c_start, int(res.nit), str(res.message),
                  {"range_rad": q_range.tolist(), "v_max_rad_s": v_max.tolist(), "u_max_v": u_max.tolist()}, peaks)


def _per_joint(v, n: int, option: str) -> np.ndarray:
    a = np.atleast_1d(np.asarray(v, float))
    if a.size == 1:
        a = np.full(n, float(a[0]))
    if a.size != n:
        raise ValueError(f"{option}: expected {'one value' if n == 1 else f'1 or {n} values (one per joint)'}, "
                         f"got {a.size}")
    return a


def _scale_into(x, feasible):
    """x scaled by 1, 0.8, 0.64, ... until it meets the limits (None if even a tiny motion does not)."""
    for k in range(60):
        xs = x * 0.8 ** k
        if feasible(xs):
            return xs
    return None


# --- the experiment ---------------------------------------------------------------------------

def trajectory_rows(four: Fourier, model, duration: float, period: float) -> dict:
    """The reference and the feed-forward of the model's values at every sample."""
    t = np.arange(int(round(duration / period)) + 1) * period
    q, qd, qdd = four.evaluate(t)
    return {"t": t, "q": q, "qd": qd, "qdd": qdd}


def excitation_config(model_spec: str, design: ExcitationDesign, periods: int, period: float, io: dict, gains: dict,
                      saturation: float, plant: dict | None = None, sweep=None) -> dict:
    """The excitation.toml document: a fopid config plus [excitation]; ``sweep``: constant-velocity sweeps after
    the Fourier periods (:mod:`fopid.runtime.identify.excite_sweep`)."""
    f = design.fourier
    n = f.a.shape[0]
    doc = {
        "experiment": {"name": "excitation", "model": model_spec,
                       "description": "identification excitation (fopid excite): Fourier trajectory, feed-forward + PD",
                       "duration": periods / f.f0, "period": period, "substeps": 2},
        "plant": dict(plant or {}),
        "reference": {"q0": f.q_start.tolist(), "r": f.q_start.tolist()},
        "controller": {"family": "PD", "mode": "feedback", "Kp": gains["Kp"], "Td": gains["Td"],
                       "saturation_v": saturation},
        "io": io,
        "excitation": {"f0_hz": f.f0, "periods": periods, "harmonics": int(f.a.shape[1]),
                       "a": f.a.tolist(), "b": f.b.tolist(), "q_start": f.q_start.tolist(),
                       "params": design.names, "condition_number": design.condition_number,
                       "feedforward": "model values (the model's own, not [plant])", "joints": n},
    }
    if sweep is not None:
        doc["experiment"]["duration"] += sweep.duration
        doc["excitation"]["velocity_sweep"] = list(sweep.velocities)
        doc["excitation"]["sweep_range_rad"] = design.limits["range_rad"]
    return doc


def with_sweep(four: Fourier, periods: int, velocities, q_range, v_max=math.inf):
    """The Fourier periods followed by the sweeps of ``velocities`` [rad/s] (or the Fourier alone)."""
    from .excite_sweep import WithSweep, make_sweep

    if not velocities:
        return four
    return WithSweep(four, periods / four.f0, make_sweep(velocities, four.q_start, q_range, v_max))


#: Keys of the [excitation] table (what excitation_config writes; f0_hz, a, b, q_start are read back).
EXCITATION_KEYS = ("f0_hz", "periods", "harmonics", "a", "b", "q_start", "params", "condition_number",
                   "feedforward", "joints", "velocity_sweep", "sweep_range_rad")


@dataclass
class ExcitationRun:
    t: np.ndarray
    r: np.ndarray
    q: np.ndarray
    y: np.ndarray
    u: np.ndarray      # applied input (after DAC, delay, amplifier limit) [V]
    u_ff: np.ndarray
    stopped: str | None


def read_excitation(path: Path) -> tuple[dict, object, Fourier]:
    """(document, validated Experiment, trajectory) of an excitation.toml."""
    from ..sim.config import ConfigError, parse_experiment
    from ..sim.tomlfile import load_toml

    path = Path(path)
    doc = load_toml(path, "--run", ValueError, kind="excitation")
    if "excitation" not in doc or not isinstance(doc["excitation"], dict):
        raise ValueError(f"--run: {path} has no [excitation] table (write one with fopid excite MODEL --out DIR)")
    exc = doc["excitation"]
    unknown = sorted(set(exc) - set(EXCITATION_KEYS))
    if unknown:
        raise ValueError(f"excitation.{unknown[0]}: unknown key; allowed: {', '.join(EXCITATION_KEYS)}")
    cfg = {k: v for k, v in doc.items() if k != "excitation"}
    try:
        ex = parse_experiment(cfg, "excitation", path.parent)
    except ConfigError:
        raise
    n = ex.n_joints
    try:
        a, b = np.array(exc["a"], float), np.array(exc["b"], float)
        f0, qs = float(exc["f0_hz"]), np.array(exc["q_start"], float)
    except (KeyError, TypeError, ValueError) as e:
        raise ValueError(f"excitation: missing or malformed key ({e}); expected f0_hz, a, b, q_start") from None
    if a.shape != b.shape or a.ndim != 2 or a.shape[0] != n or qs.shape != (n,):
        raise ValueError(f"excitation.a, .b, .q_start: expected {n} rows (one per joint) of equal length")
    if not (np.isfinite(a).all() and np.isfinite(b).all() and math.isfinite(f0) and f0 > 0):
        raise ValueError("excitation: coefficients and f0_hz must be finite (f0_hz > 0)")
    four = Fourier(f0, a, b, qs)
    if "velocity_sweep" in exc:
        try:
            vs = [float(v) for v in exc["velocity_sweep"]]
            rng_ = np.array(exc.get("sweep_range_rad", [1.0] * n), float)
            periods = int(exc.get("periods", 1))
        except (TypeError, ValueError):
            raise ValueError("excitation.velocity_sweep: expected a list of velocities [rad/s] (and sweep_range_rad, "
                             "one range per joint)") from None
        four = with_sweep(four, periods, vs, rng_)
    return doc, ex, four


#: Seconds the rig holds the start pose (under the same loop) before the excitation and the log begin.
PREROLL_S = 0.5


def run_excitation(ex, four: Fourier, progress=None, preroll_s: float = PREROLL_S) -> ExcitationRun:
    """The excitation on the simulated rig of ``ex`` (module docstring).

    Parameters
    ----------
    ex : Experiment
        The excitation experiment (:func:`excitation_config`, validated).
    four : Fourier
        The trajectory.
    progress : callable, optional
        Called with progress messages.
    preroll_s : float
        How long the start pose is held before the excitation [s] (not logged: the log starts from
        a settled hold, as on a real rig).

    Returns
    -------
    ExcitationRun
        t [s], the reference r and position q [rad], the measured y and the input u [V].
    """
    from ..sim.controllers import Controllers
    from ..sim.loop import make_io
    from fopid.generated import servoio

    m = ex.model
    nj, h, N = ex.n_joints, ex.period, ex.samples
    P = int(round(preroll_s / h))
    p_rig = m.parameters(**ex.params)
    p_ff = m.parameters()
    io = make_io(ex)
    ctrl = Controllers(list(ex.joints), h)
    lead = 0.5 * h + (h if ex.io.delayed else 0.0)
    t = np.arange(N + 1) * h
    qr_, _, _ = four.evaluate(t)
    tl = np.maximum(np.arange(-P, N + 1) * h + lead, 0.0)     # the hold: the start pose at rest
    ql, qdl, qddl = four.evaluate(tl)
    reg = _regressor_of(m)
    uff = reg.regressor_rows(ql, qdl, qddl, p_ff) @ reg.monomials(p_ff)   # u = Y phi: the inverse dynamics
    ref = np.vstack([np.tile(four.q_start, (P, 1)), qr_])
    sat = ex.joints[0].u_max
    x = np.zeros(m.N_STATES)
    x[:nj] = four.q_start
    x_next = np.zeros_like(x)
    y, ufb, ua = np.zeros(nj), np.zeros(nj), np.zeros(nj)
    rec_q, rec_y, rec_u = np.empty((N + 1, nj)), np.empty((N + 1, nj)), np.empty((N + 1, nj))
    lo = np.array([a for a, _ in ex.joint_limits])
    hi = np.array([b for _, b in ex.joint_limits])
    jout = np.zeros(1)
    step = m._ext().plant_step
    stopped, last = None, N
    for i in range(P + N + 1):
        tk, k = i * h, i - P
        io.measure(x, tk, y)
        ctrl.step(tk, ref[i], y, ufb)
        u = np.clip(uff[i] + ufb, -sat, sat)
        io.actuate(u, tk, ua)
        if k >= 0:
            rec_q[k], rec_y[k], rec_u[k] = x[:nj], y, ua
        if k == N:
            break
        try:
            step(x, ua, p_rig, h, int(ex.substeps), x_next)
        except (FloatingPointError, ValueError):
            stopped, last = f"state non-finite after t = {k * h:.4f} s (diverged)", max(k, -1)
            break
        x, x_next = x_next, x
        j = servoio.first_outside(lo, hi, x[:nj], jout)
        if j >= 0:
            stopped, last = f"joint {j + 1} beyond its limit [{lo[j]:g}, {hi[j]:g}] rad at t = {(k + 1) * h:.4f} s", max(k, -1)
            break
        if progress and k > 0 and k % 20000 == 0:
            progress(f"excitation run: {k * h:.1f} of {N * h:.1f} s")
    m_ = last + 1
    return ExcitationRun(t[:m_], qr_[:m_], rec_q[:m_], rec_y[:m_], rec_u[:m_], uff[P:P + m_], stopped)


def _regressor_of(model):
    from .model import load_regressor

    return load_regressor(model)
