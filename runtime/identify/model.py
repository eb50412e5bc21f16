"""Identification of named physical parameters of a chain model from logged joint data.

1. **Regressor.** The derive stage wrote ``regressor_<model>``: u = Y(q, qd, qdd) phi(p) exactly
   ([R] eq. 48 for the chain), phi_k = prod_i p_i^e_ik monomials of the model's parameters
   (:mod:`fopid.derive.symbolic.regressor`). For the requested names S, every column's monomial
   splits into its S part and the rest; the rest is a number at the held values (the model's,
   or a config's [plant]), and columns with the same S part add up. The columns whose S part
   is empty are known: u - Y_0 = A phi_S(theta), A = the grouped columns, phi_S the distinct
   monomials in S (e.g. for m3, L3: m3, m3 L3, m3 L3^2).
2. **Signals.** qd, qdd from the logged positions, and u, by the same zero-phase
   Butterworth filter (:mod:`fopid.runtime.identify.filters`), u first moved half a
   period back (a ZOH input u_k acts over [t_k, t_k + h): its centre is t_k + h/2); the
   filtered rows are decimated to 4x the cutoff (Gautier's parallel filtering, which also
   keeps the residuals nearly uncorrelated) and the fit uses the first (1 - validation) of
   the record.
3. **Least squares.** Weighted least squares (each joint's rows divided by its residual
   standard deviation from an ordinary pass). The condition number and the numerical rank
   of A are those of its column-normalized form (SVD, singular values below
   :data:`RANK_RTOL` times the largest count as zero); a rank deficiency is reported with the
   combinations the data do determine (pivoted QR: dependent columns as combinations of
   independent ones, i.e. base parameters). theta follows from phi_S by a bounded non-linear
   least-squares fit of the same residuals in theta (started from the log-linear solution
   log phi = E log theta), and theta is identifiable when the Jacobian A dphi/dtheta has full
   rank; otherwise the request is refused naming the combinations, and so is a parameter whose
   standard deviation exceeds :data:`MAX_RELATIVE_STD` of its value (excited too weakly: the message
   names the weakest combination, the smallest singular direction of the Jacobian). cov(theta) = s^2
   (J^T W J)^-1, s^2 = weighted RSS/(m - p), the standard deviations inflated for the residuals'
   lag-1 autocorrelation (:mod:`fopid.runtime.identify.stats`).
4. **Output error** (``config``, for parameters outside the regressor's monomials -- the
   kinematic ones -- and as a refinement of all): the closed-loop experiment of the config
   that recorded the data, simulated by the batch kernel (``run_kernel``: controller, servo
   I/O, plant) at the candidate parameters, its positions fitted to the logged ones by
   scipy.optimize.least_squares (bounded, at most :data:`MAX_OE_EVALUATIONS` evaluations), started
   from the least-squares estimates when they are precise (relative std < :data:`LS_START_RTOL`),
   else from the model's values. The simulated loop has no encoder or DAC quantization and no
   noise (they would make the cost a staircase in the parameters; the rig's are in the data),
   and keeps the delay, clipping and amplifier limit of the config.
"""
from __future__ import annotations

import importlib
import math
from dataclasses import dataclass, field, replace
from fractions import Fraction
from pathlib import Path

import numpy as np
from scipy.linalg import qr
from scipy.optimize import least_squares

from fopid.generated import _clib

from ..sim.models import import_from_folder

from . import DEFAULT_CUTOFF_HZ, DEFAULT_VALIDATION, VALIDATION_RANGE, filters
from .data import Data, DataError, check_joints
from .diagnose import bound_warnings, p_text, residual_warnings
from .model_friction import FRICTION_KINDS, friction_columns, split_names
from .stats import ar1_factor, filter_rho_limit, nrmse, quantization_step, systematic, whiteness

__all__ = ["RANK_RTOL", "MAX_RELATIVE_STD", "MAX_EVALUATIONS", "MAX_OE_EVALUATIONS",
           "LS_START_RTOL", "MAX_LS_ROWS", "IdentificationError", "load_regressor",
           "Selection", "select", "Signals", "prepare", "LinearFit", "base_combinations",
           "linear_fit", "OutputErrorFit", "check_config", "output_error_fit",
           "ModelIdentification", "classify", "identify_model"]

#: Singular values below this fraction of the largest (column-normalized A) count as zero.
RANK_RTOL = 1e-6
#: A parameter whose standard deviation exceeds this fraction of its value is not identified: refused.
MAX_RELATIVE_STD = 0.5
#: Function evaluations of the theta fit and of the output-error refinement, at most.
MAX_EVALUATIONS = 500
MAX_OE_EVALUATIONS = 200
#: The least-squares estimates start the output error only if each one's relative std is below this.
LS_START_RTOL = 0.05
#: Rows of the least-squares problem, at most (after decimation).
MAX_LS_ROWS = 2_000_000


#: What a systematic residual of the model's fit usually is (the warnings' and refusals' sentence).
MODEL_CAUSES = ("unmodelled friction (add coulomb_v<j> to --params: the regressor gains a sign(qd_j) column), "
                "a parameter held at a wrong value, an input delay, or dynamics the model lacks (backlash, "
                "elasticity, inductance)")


def FRICTION_NAMES_OF(names) -> set:  # noqa: N802 (a set of names, read as a constant)
    """The friction parameters among ``names`` (:mod:`fopid.runtime.identify.model_friction`)."""
    return {k for k in names if any(k.startswith(p) and k[len(p):].isdigit() for p in FRICTION_KINDS)}


class IdentificationError(ValueError):
    """A request that cannot be answered from these data; the message names the parameters or combination."""


def load_regressor(model):
    """The generated regressor module of a model (``regressor_<module>`` beside the model's module).

    Parameters
    ----------
    model : str, Path or module
        The model (:func:`~fopid.runtime.sim.models.load_model`).

    Returns
    -------
    module
        The generated regressor u = Y(q, qd, qdd) phi and its parameter names.

    Raises
    ------
    ValueError
        A model without a generated regressor (derive it again), named.
    """
    module = Path(model.__file__).stem
    folder = Path(model.HERE)
    name = f"regressor_{module}"
    path = folder / f"{name}.py"
    if not path.is_file():
        raise IdentificationError(f"model: {folder} has no {name}.py (derived before identification existed); "
                                  "derive the model again (fopid derive --model FILE --out DIR)")
    if folder.resolve() == _clib.HERE.resolve():
        return importlib.import_module(f"fopid.generated.{name}")
    return import_from_folder(path, "regressor")


def _monomial_text(exps: dict) -> str:
    parts = []
    for k, e in exps.items():
        parts.append(k if e == 1 else f"{k}^{e}" if Fraction(e).denominator == 1 else f"{k}^({e})")
    return "*".join(parts) or "1"


@dataclass
class Selection:
    """The regressor's columns grouped for the requested names ``linear`` (the rest held)."""

    linear: list[str]
    groups: list[dict]          # per group: {name: exponent} over ``linear`` (non-empty)
    combine: np.ndarray         # (columns, groups): Y @ combine = A
    known: np.ndarray           # (columns,): Y @ known = the part with no requested parameter

    @property
    def labels(self) -> list[str]:
        return [_monomial_text(g) for g in self.groups]

    def exponents(self) -> np.ndarray:
        return np.array([[float(g.get(k, 0)) for k in self.linear] for g in self.groups])

    def phi(self, theta: np.ndarray) -> np.ndarray:
        """phi_g = prod_j theta_j^E_gj."""
        E = self.exponents()
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.prod(np.where(E != 0, np.power(np.asarray(theta, float)[None, :], E), 1.0), axis=1)

    def dphi(self, theta: np.ndarray) -> np.ndarray:
        """d phi / d theta (groups x names): E_gj theta_j^(E_gj - 1) prod_(i != j) theta_i^E_gi."""
        E = self.exponents()
        th = np.asarray(theta, float)
        with np.errstate(divide="ignore", invalid="ignore"):
            P = np.where(E != 0, np.power(th[None, :], E), 1.0)
            D = np.zeros_like(E)
            for j in range(E.shape[1]):
                others = np.prod(np.delete(P, j, axis=1), axis=1)
                D[:, j] = np.where(E[:, j] != 0, E[:, j] * np.power(th[j], E[:, j] - 1.0), 0.0) * others
        return D


def select(reg, values: dict, linear: list[str]) -> Selection:
    """Group the columns of ``reg`` for the names ``linear``; the others at ``values``."""
    groups: dict[tuple, int] = {}
    glist: list[dict] = []
    nk = reg.N_COLUMNS
    entries = []
    known = np.zeros(nk)
    for k, (_, exps) in enumerate(reg.COLUMNS):
        key = tuple((n, exps[n]) for n in linear if n in exps)
        coef = 1.0
        for n, e in exps.items():
            if n not in linear:
                coef *= float(values[n]) ** float(e)
        if not key:
            known[k] = coef
            continue
        if key not in groups:
            groups[key] = len(glist)
            glist.append(dict(key))
        entries.append((k, groups[key], coef))
    C = np.zeros((nk, len(glist)))
    for k, g, c in entries:
        C[k, g] = c
    return Selection(list(linear), glist, C, known)


@dataclass
class Signals:
    """Filtered, decimated rows: q, qd, qdd (N, n), u (N, n); ``fit`` marks the fit part."""

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    u: np.ndarray
    fit: np.ndarray
    filter: dict
    decimation: int


def prepare(data: Data, cutoff_hz: float, validation: float) -> Signals:
    """Section 2 of the module docstring."""
    zf = filters.design_filter(cutoff_hz, data.period)
    n = data.samples
    if n < zf.min_samples:
        raise DataError(f"data: {data.source} has {n} samples; at --cutoff {cutoff_hz:g} Hz the filter drops "
                        f"{zf.edge} at each end; allowed: at least {zf.min_samples} samples (a longer log or a "
                        "higher cutoff)")
    u_c = np.vstack([data.u[:1], 0.5 * (data.u[1:] + data.u[:-1])])
    dec = max(1, int(1.0 / (4.0 * cutoff_hz * data.period)))
    idx = np.arange(n)[zf.inner(n)][::dec]
    q, qd, qdd = (a[idx] for a in zf.derivatives(data.y))
    u = zf.apply(u_c)[idx]
    n_fit = int(round(n * (1.0 - validation)))
    return Signals(data.t[idx], q, qd, qdd, u, idx < n_fit,
                   {**zf.describe(), "decimation": dec, "rows": int(idx.size)}, dec)


@dataclass
class LinearFit:
    names: list[str]
    theta: np.ndarray
    std: np.ndarray
    phi: np.ndarray
    phi_std: np.ndarray
    labels: list[str]
    condition_number: float
    rank: int
    singular_values: list[float]
    base: list[str]
    joint_sigma: np.ndarray
    fits: dict
    u_hat: np.ndarray = field(repr=False, default=None)
    evaluations: int = 0
    std_white: np.ndarray = None
    rho: float = 0.0
    residuals: dict = field(default_factory=dict)
    excluded_rows: int | None = None


def _name_combination(labels, vec, tol=1e-9) -> str:
    """``J_g + 4290.25*J_m``: the terms of a combination, scaled so that the smallest coefficient is 1
    (written first), the others in order."""
    vec = np.asarray(vec, float)
    keep = [i for i in range(len(vec)) if abs(vec[i]) > tol * np.abs(vec).max()]
    lead = min(keep, key=lambda i: abs(vec[i]))
    vec = vec / vec[lead]
    out = []
    for i in [lead] + [i for i in keep if i != lead]:
        c, lab = vec[i], labels[i]
        s = lab if math.isclose(abs(c), 1.0, rel_tol=1e-9) else f"{abs(c):.6g}*{lab}"
        out.append(("- " if c < 0 else "+ ") + s)
    text = " ".join(out)
    return text[2:] if text.startswith("+ ") else text


def base_combinations(A: np.ndarray, labels: list[str], rank: int) -> list[str]:
    """The combinations of the columns' monomials that the data determine: the independent columns
    of a pivoted QR, each with the dependent columns expressed through it (base parameters)."""
    norms = np.linalg.norm(A, axis=0)
    norms = np.where(norms > 0, norms, 1.0)
    An = A / norms
    _, _, piv = qr(An, mode="economic", pivoting=True)
    ind, dep = list(piv[:rank]), list(piv[rank:])
    out = []
    if dep and ind:
        beta, *_ = np.linalg.lstsq(An[:, ind], An[:, dep], rcond=None)  # An_dep = An_ind beta
        for a, b in enumerate(ind):
            vec = np.zeros(len(labels))
            vec[b] = 1.0
            for c, d in enumerate(dep):
                # A_d = beta |A_d|/|A_b| A_b, so A_b phi_b + A_d phi_d = A_b (phi_b + beta |A_d|/|A_b| phi_d)
                vec[d] = beta[a, c] * norms[d] / norms[b]
            out.append(_name_combination(labels, vec))
    else:
        out = [labels[b] for b in ind]
    return out


def _lower(names, bounds, theta0) -> np.ndarray:
    """Lower bounds of the fit: the model's; a strict bound moved in by 1e-12 of the start value."""
    out = []
    for k, t0 in zip(names, theta0):
        lb, strict = bounds[k]
        out.append(lb + 1e-12 * max(abs(lb), abs(float(t0)), 1e-300) if strict else lb)
    return np.array(out, float)


def linear_fit(reg, sel: Selection, sig: Signals, params: np.ndarray, start: dict, lower: dict,
               extra: np.ndarray | None = None, keep: np.ndarray | None = None) -> LinearFit:
    """The weighted least-squares fit of section 3 of the module docstring; ``extra`` (N, n, F): columns of
    the last F groups of ``sel`` beyond the regressor's (friction, :mod:`fopid.runtime.identify.model_friction`),
    ``keep`` (N, n): the rows used (the others get weight 0)."""
    Yall = reg.regressor_rows(sig.q, sig.qd, sig.qdd, params)          # (N, n, K)
    A_all = Yall @ sel.combine                                          # (N, n, G)
    if extra is not None:
        A_all = np.concatenate([A_all, extra], axis=2)
    b_all = sig.u - Yall @ sel.known                                    # (N, n)
    N, n, G = A_all.shape
    fit = sig.fit
    kept = np.ones((N, n), bool) if keep is None else keep
    kf = kept[fit].reshape(-1).astype(float)
    A, b = A_all[fit].reshape(-1, G) * kf[:, None], b_all[fit].reshape(-1) * kf
    m = int(kf.sum())
    if m < 2 * G:
        raise DataError(f"data: {m} equations after filtering for {G} unknown combinations; allowed: at least "
                        f"{2 * G} (a longer log" + (", moving more: rows at rest are not used for friction"
                                                    if keep is not None else "") + ")")
    # ordinary pass -> per-joint residual std -> weighted pass
    phi0, *_ = np.linalg.lstsq(A, b, rcond=None)
    res = (b - A @ phi0).reshape(-1, n)
    cnt = np.maximum(kf.reshape(-1, n).sum(axis=0), 1.0)
    sigma = np.sqrt(np.sum(res ** 2, axis=0) / cnt)
    sigma = np.where(sigma > 0, sigma, max(float(sigma.max()), 1e-300))
    w = np.tile(1.0 / sigma, A.shape[0] // n)
    Aw, bw = A * w[:, None], b * w
    norms = np.linalg.norm(Aw, axis=0)
    labels = sel.labels
    vanish = [labels[g] for g in range(G) if not norms[g] > RANK_RTOL * max(norms.max(), 1e-300)]
    sv = np.linalg.svd(Aw / np.where(norms > 0, norms, 1.0), compute_uv=False)
    rank = int(np.sum(sv > RANK_RTOL * sv[0])) if sv.size and sv[0] > 0 else 0
    cond = float(sv[0] / sv[-1]) if sv[-1] > 0 else math.inf
    base = base_combinations(Aw, labels, rank)
    names = sel.linear
    if vanish:
        affected = sorted({k for g, lab in zip(sel.groups, labels) if lab in vanish for k in g})
        raise IdentificationError(
            f"--params {','.join(names)}: the data do not excite {', '.join(vanish)} (its regressor column is "
            f"zero to {RANK_RTOL:g} of the largest); {', '.join(affected)} cannot all be identified from these data")
    if rank < len(names):
        raise IdentificationError(
            f"--params {','.join(names)}: {len(names)} parameters, but the data determine only {rank} "
            f"combination(s) of them (numerical rank of the regressor, tolerance {RANK_RTOL:g}): "
            + "; ".join(base) + ". Identify fewer parameters, hold the others at known values, or excite more")
    phi_ls, *_ = np.linalg.lstsq(Aw, bw, rcond=None)
    # theta from phi: the log-linear solution log phi = E log theta as the start (when every group is
    # determined and positive), then the bounded fit of the same weighted residuals in theta
    E = sel.exponents()
    theta0 = np.array([start[k] for k in names], float)
    pos = phi_ls > 0
    if rank == G and pos.sum() >= len(names) and np.linalg.matrix_rank(E[pos]) == len(names):
        lt, *_ = np.linalg.lstsq(E[pos], np.log(phi_ls[pos]), rcond=None)
        if np.all(np.isfinite(np.exp(lt))):
            theta0 = np.exp(lt)
    for k in FRICTION_NAMES_OF(names):
        if not theta0[names.index(k)] > 0:
            # a friction term is its own group: its least-squares value, kept positive for the scaling
            theta0[names.index(k)] = max(float(phi_ls[sel.groups.index({k: 1})]), 1e-6 * float(np.abs(b).max()))
    lo_eff = _lower(names, lower, theta0)
    theta0 = np.maximum(theta0, lo_eff)
    scale = np.maximum(np.abs(theta0), 1e-12)

    def resid(th):
        return Aw @ sel.phi(th) - bw

    def jac(th):
        return Aw @ sel.dphi(th)

    sol = least_squares(resid, theta0, jac=jac, bounds=(lo_eff, np.full(len(names), np.inf)), x_scale=scale,
                        method="trf", max_nfev=MAX_EVALUATIONS, xtol=1e-14, ftol=1e-14, gtol=1e-12)
    th = sol.x
    J = jac(th)
    Jn = J * np.where(np.abs(th) > 0, np.abs(th), 1.0)
    svt = np.linalg.svd(Jn / np.where(np.linalg.norm(Jn, axis=0) > 0, np.linalg.norm(Jn, axis=0), 1.0),
                        compute_uv=True)
    s_t = svt[1]
    if s_t[-1] <= RANK_RTOL * s_t[0]:
        v = svt[2][-1]
        v = v / np.abs(v).max()
        direction = ", ".join(f"{'+' if c > 0 else '-'}{abs(c):.3g} log {k}" for c, k in zip(v, names)
                              if abs(c) > 1e-6)
        raise IdentificationError(
            f"--params {','.join(names)}: the data determine the monomials {'; '.join(base)} but not the "
            f"parameters separately (the fit is unchanged along {direction}); identify fewer parameters")
    r = sol.fun
    dof = max(m - len(names), 1)
    s2 = float(r @ r) / dof
    cov = s2 * np.linalg.inv(J.T @ J)
    inflate, rho = ar1_factor(r.reshape(-1, n), len(names))
    std_white = np.sqrt(np.maximum(np.diag(cov), 0.0))
    std = std_white * inflate
    rr = r.reshape(-1, n)          # (excluded rows are exact zeros: they keep the rows' time order)
    white = whiteness(rr)
    white["std_factor"] = inflate
    # filtered rows: a lag-1 correlation up to the filter's own is not a model error
    f = sig.filter
    if "order" in f and "cutoff_hz" in f and rr.shape[0] > 1:   # (rows built by hand carry no filter)
        white["filter_rho"] = filter_rho_limit(f["order"], f["cutoff_hz"] * float(np.median(np.diff(sig.t))),
                                               rr.shape[0])
    rel = std / np.maximum(np.abs(th), 1e-300)
    if np.any(rel > MAX_RELATIVE_STD):
        why = ("Excite more (fopid excite), record longer, or identify fewer parameters" if not systematic(white) else
               f"The residuals are not white (lag-1 autocorrelation {white['lag1_worst']:.3g}, Ljung-Box "
               f"{p_text(white['ljung_box']['p_value'])}): an effect the model lacks is the likelier cause than weak "
               f"excitation -- usually {MODEL_CAUSES}")
        v = svt[2][-1]
        v = v / np.abs(v).max()
        weakest = " ".join(f"{'+' if c > 0 else '-'}{abs(c):.2g} d{k}/{k}" for c, k in zip(v, names) if abs(c) > 0.05)
        worst = int(np.argmax(rel))
        raise IdentificationError(
            f"--params {','.join(names)}: these data determine {names[worst]} only to {100 * rel[worst]:.3g} % (one "
            f"standard deviation; allowed: at most {100 * MAX_RELATIVE_STD:g} %); the weakest combination is "
            f"{weakest}. {why}")
    # phi (the groups) with their own covariance, for the report
    Ginv = np.linalg.pinv(Aw.T @ Aw)
    phi_std = np.sqrt(np.maximum(np.diag(s2 * Ginv), 0.0)) * inflate
    u_hat = np.einsum("ijk,k->ij", A_all, sel.phi(th)) + (sig.u - b_all)
    fits = {}
    for part, mask in (("fit", fit), ("validation", ~fit)):
        if mask.sum() >= 2:
            fits[part] = {"voltage": [nrmse(sig.u[mask, j], u_hat[mask, j]) for j in range(n)]}
    return LinearFit(names, th, std, sel.phi(th), phi_std, labels, cond, rank, [float(x) for x in sv], base, sigma,
                     fits, u_hat, int(sol.nfev), std_white, rho, white,
                     None if keep is None else int(N * n - kept.sum()))


# --- output error through the batch kernel --------------------------------------------------------

@dataclass
class OutputErrorFit:
    names: list[str]
    theta: np.ndarray
    std: np.ndarray
    condition_number: float
    fits: dict
    evaluations: int
    status: str
    q_sim: np.ndarray = field(repr=False, default=None)
    n_fit: int = 0
    std_white: np.ndarray = None
    rho: float = 0.0
    residuals: dict = field(default_factory=dict)
    lower: np.ndarray = None
    start: np.ndarray = None


def check_config(ex, model, data: Data) -> None:
    if ex.model.MODEL_NAME != model.MODEL_NAME:
        raise DataError(f"--config: its experiment.model is {ex.model.MODEL_NAME!r}, the model is {model.MODEL_NAME!r}")
    if not math.isclose(ex.period, data.period, rel_tol=1e-6):
        raise DataError(f"--config: experiment.period = {ex.period} s, the data's period is {data.period:.6g} s; "
                        "the config must be the experiment that recorded the data")
    if data.samples > ex.samples + 1:
        raise DataError(f"--config: the experiment has {ex.samples + 1} samples, the data {data.samples}; the config "
                        "must be the experiment that recorded the data (experiment.duration)")


def output_error_fit(ex, model, data: Data, names: list[str], start: dict, values: dict, validation: float,
                     progress=None) -> OutputErrorFit:
    """Section 4 of the module docstring: the closed loop of ``ex`` at the candidates, fitted to data.y."""
    from fopid.generated.loop import ROW_GROUPS

    from ..sim.kernel import KernelRun

    check_config(ex, model, data)
    # the simulated loop without encoder/DAC quantization and noise: the cost is then smooth in the
    # parameters (quantization makes it a staircase that finite differences cannot follow); delay,
    # clipping and the amplifier limit stay
    ex_sim = replace(ex, io=replace(ex.io, noise_std_rad=0.0, encoder_counts_per_rev=0, dac_bits=0))
    nj = model.n_joints
    n = data.samples
    n_fit = int(round(n * (1.0 - validation)))
    y = data.y
    yscale = np.maximum(y[:n_fit].std(axis=0), 1e-9)
    theta0 = np.array([start[k] for k in names], float)
    lo = _lower(names, model.BOUNDS, theta0)
    hi = np.full(len(names), 1e12)
    theta0 = np.clip(theta0, lo, hi)
    count = [0]

    def simulate(th):
        # a new kernel set-up per candidate: the servo I/O depends on n and K_A (encoders, amplifier)
        kr = KernelRun(replace(ex_sim, params={**values, **dict(zip(names, map(float, th)))}))
        kr.call()
        rows, width, iq = int(kr.status[0]), len(ROW_GROUPS) * nj, ROW_GROUPS.index("q") * nj  # the kernel's row
        return kr.traj[:rows * width].reshape(rows, width)[:, iq:iq + nj]

    def resid(th):
        count[0] += 1
        if progress and count[0] % 10 == 0:
            progress(f"output error: {count[0]} simulations")
        try:
            q = simulate(th)
        except (ValueError, FloatingPointError):
            return np.full(n_fit * nj, 1e3)
        if q.shape[0] < n_fit:
            out = np.full((n_fit, nj), 1e3)
            out[:q.shape[0]] = (q - y[:q.shape[0]]) / yscale
            return out.reshape(-1)
        return ((q[:n_fit] - y[:n_fit]) / yscale).reshape(-1)

    sol = least_squares(resid, theta0, bounds=(lo, hi), x_scale=np.maximum(np.abs(theta0), 1e-12), method="trf",
                        diff_step=1e-4, max_nfev=MAX_OE_EVALUATIONS, xtol=1e-10, ftol=1e-12, gtol=1e-10)
    th = sol.x
    J = sol.jac
    r = sol.fun
    s2 = float(r @ r) / max(r.size - th.size, 1)
    Jn = J * np.where(np.abs(th) > 0, np.abs(th), 1.0)
    cn = np.linalg.norm(Jn, axis=0)
    sv = np.linalg.svd(Jn / np.where(cn > 0, cn, 1.0), compute_uv=False)
    cond = float(sv[0] / sv[-1]) if sv[-1] > 0 else math.inf
    if not sv[-1] > RANK_RTOL * sv[0]:
        raise IdentificationError(f"--params {','.join(names)}: the closed-loop run does not determine these "
                                  f"parameters (the output-error Jacobian has rank < {len(names)}); "
                                  "identify fewer parameters or record a richer experiment")
    cov = s2 * np.linalg.inv(J.T @ J)
    std_white = np.sqrt(np.maximum(np.diag(cov), 0.0))
    inflate, rho = ar1_factor(r.reshape(-1, nj), th.size)
    std = std_white * inflate
    # the residuals are scaled per joint: the quantization's step in the same scale (the largest joint's): the
    # config's encoder on the motor shaft, 2 pi/(counts n) at the joint (servo_io's count scale), else the log's
    # lattice
    if not ex.io.ideal and ex.io.encoder_counts_per_rev > 0:
        gear = np.broadcast_to(np.asarray(model.gear_ratio(model.parameters(**{**values, **dict(zip(names, th))})),
                                          float), (nj,))
        steps = [2 * math.pi / (ex.io.encoder_counts_per_rev * float(g)) for g in gear]
    else:
        steps = [quantization_step(y[:n_fit, j]) for j in range(nj)]
    qstep = None if None in steps else max(st / sc for st, sc in zip(steps, yscale))
    white = whiteness(r.reshape(-1, nj), qstep)
    white["std_factor"] = inflate
    q = simulate(th)
    m = min(q.shape[0], n)
    fits = {"fit": {"position": [nrmse(y[:min(n_fit, m), j], q[:min(n_fit, m), j]) for j in range(nj)]}}
    if m > n_fit + 1:
        fits["validation"] = {"position": [nrmse(y[n_fit:m, j], q[n_fit:m, j]) for j in range(nj)]}
    return OutputErrorFit(names, th, std, cond, fits, int(sol.nfev), sol.message, q[:m], n_fit, std_white, rho,
                          white, lo, theta0)


# --- the whole request ---------------------------------------------------------------------------

@dataclass
class ModelIdentification:
    model: object
    names: list[str]
    values: dict                  # all parameter values after identification
    start: dict
    linear: LinearFit | None
    output_error: OutputErrorFit | None
    signals: Signals | None
    data: Data
    notes: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)

    def parameters(self) -> dict:
        return {k: float(self.values[k]) for k in self.names}

    def std(self) -> dict:
        src = self.output_error or self.linear
        return {k: float(v) for k, v in zip(src.names, src.std)}


def classify(model, reg, names: list[str]) -> tuple[list[str], list[str]]:
    """(linear, output-error-only) of the requested names; unknown or absent names are errors."""
    known = list(model.PARAMETER_NAMES)
    if not names:
        raise ValueError(f"--params: no parameter named; allowed: comma-separated names of {', '.join(known)}")
    seen = set()
    for k in names:
        if k not in known:
            raise ValueError(f"--params: {k!r} is not a parameter of {model.MODEL_NAME}; known: {', '.join(known)}")
        if k in seen:
            raise ValueError(f"--params: {k!r} is named twice")
        seen.add(k)
    in_columns = {n for _, e in reg.COLUMNS for n in e}
    for k in names:
        if k in reg.ABSENT or (k in reg.LINEAR and k not in in_columns):
            raise IdentificationError(f"--params: {k} does not enter the dynamics of {model.MODEL_NAME} (eq. 48 "
                                      "without inductance): no data can identify it")
    return [k for k in names if k in reg.LINEAR], [k for k in names if k not in reg.LINEAR]


def identify_model(model, data: Data, names: list[str], values: dict | None = None, config=None,
                   cutoff_hz: float = DEFAULT_CUTOFF_HZ, validation: float = DEFAULT_VALIDATION, progress=None) -> ModelIdentification:
    """Identify named parameters of a chain model from a log: least squares on the generated
    regressor, then output error through the batch kernel when ``config`` is given (module docstring).

    Parameters
    ----------
    model : str, Path or module
        The model (:func:`~fopid.runtime.sim.models.load_model`).
    data : Data
        The log.
    names : list of str
        The parameters identified.
    values : dict, optional
        The held values of the other parameters (default the model's).
    config : Experiment, optional
        The experiment that recorded the data (for the output-error stage).
    cutoff_hz : float
        The zero-phase filter's cutoff [Hz] for the derivatives of the positions.
    validation : float
        The final fraction of the log held back for validation (0 .. 0.5).
    progress : callable, optional
        Called with progress messages.

    Returns
    -------
    ModelIdentification
        The values, their standard deviations, the fit and validation errors.

    Raises
    ------
    ValueError
        An unknown name, an unidentifiable set (naming the dependent columns), or an option out of range.
    """
    if not (VALIDATION_RANGE[0] <= validation <= VALIDATION_RANGE[1]):
        raise ValueError(f"--validation: {validation!r} is out of range; allowed: {VALIDATION_RANGE[0]} .. "
                         f"{VALIDATION_RANGE[1]}")
    check_joints(data, model.n_joints, model.MODEL_NAME, model.joint_names)
    reg = load_regressor(model)
    if not names:
        classify(model, reg, names)       # its message: no parameter named
    model_names, fric = split_names(list(names), model.n_joints)
    if fric and config is not None:
        raise IdentificationError(f"--params {', '.join(f[0] for f in fric)}: friction is identified by the least "
                                  "squares on the regressor (sign(qd) columns), not by the output error: drop "
                                  "--config, or identify the friction first and the rest with --config")
    lin, oe = classify(model, reg, model_names) if model_names else ([], [])
    lin = lin + [f[0] for f in fric]
    try:
        model.parameters(**dict(values or {}))
    except ValueError as exc:
        raise ValueError(f"--hold: {exc}".replace("params.", "")) from None
    values = dict(model.DEFAULTS) | dict(values or {})
    if config is not None:
        values |= dict(config.params)
    if oe and config is None:
        kinds = ", ".join(f"{k} ({'kinematic: it shapes the regressor columns' if k in reg.KINEMATIC else 'not a sum of monomials'})"
                          for k in oe)
        raise IdentificationError(f"--params: {kinds} does not enter the regressor linearly; its identification "
                                  "needs the output-error refinement through the closed loop: give --config, the "
                                  "experiment that recorded the data")
    values |= {f[0]: 0.0 for f in fric if f[0] not in values}
    start = {k: float(values[k]) for k in names}
    notes = []
    lf = sig = None
    if lin and oe:
        notes.append(f"least squares skipped: {', '.join(oe)} {'is' if len(oe) == 1 else 'are'} outside the regressor "
                     "and, held at the model's values, would bias the other estimates; the output error starts from "
                     "the model's values")
    elif lin:
        if progress:
            progress("filtering and building the regressor")
        sig = prepare(data, cutoff_hz, validation)
        if sig.q.shape[0] * model.n_joints > MAX_LS_ROWS:
            raise DataError(f"data: {sig.q.shape[0] * model.n_joints} regression rows; allowed: at most {MAX_LS_ROWS}")
        fnames = [f[0] for f in fric]
        sel = select(reg, values, [k for k in lin if k not in fnames])
        extra = keep = None
        if fric:
            sel = replace(sel, linear=sel.linear + fnames, groups=sel.groups + [{k: 1} for k in fnames])
            extra, keep = friction_columns(sig, fric, model.n_joints, cutoff_hz)
        p = model.parameters(**{k: v for k, v in values.items() if k not in fnames})
        try:
            lf = linear_fit(reg, sel, sig, p, start, {**model.BOUNDS, **{k: (0.0, False) for k in fnames}}, extra, keep)
        except IdentificationError as exc:
            if config is None:
                raise
            notes.append(f"least squares skipped: {exc}; the output error starts from the model's values")
        if lf is not None:
            rel = lf.std / np.maximum(np.abs(lf.theta), 1e-300)
            if config is not None and not np.all(rel < LS_START_RTOL):
                notes.append(f"least-squares estimates not used as the output error's start (relative std up to "
                             f"{rel.max():.3g} > {LS_START_RTOL:g}: these data hardly excite the regressor); it "
                             "starts from the model's values")
            else:
                for k, v in zip(lf.names, lf.theta):
                    start[k] = float(v)
    oef = None
    if config is not None:
        if progress:
            progress("output error through the batch kernel")
        oef = output_error_fit(config, model, data, names, start, values, validation, progress)
        final = dict(zip(oef.names, map(float, oef.theta)))
    else:
        final = {k: float(v) for k, v in zip(lf.names, lf.theta)}
    values = {**values, **final}
    src = oef or lf
    every = {j for _, kind, j in fric if kind == "coulomb_v"} == set(range(model.n_joints))
    causes = MODEL_CAUSES if not every else MODEL_CAUSES.replace(
        "unmodelled friction (add coulomb_v<j> to --params: the regressor gains a sign(qd_j) column)",
        "friction that is not Coulomb's or viscous (stiction, Stribeck)")
    if oef is not None:
        causes = ("the simulated loop's missing encoder and DAC quantization (left out by design, for a smooth cost: "
                  "their effect on the run stays in the residual), " + causes)
    warns = residual_warnings(src.residuals, src.residuals["std_factor"], causes)
    lower = {k: (model.BOUNDS[k][0] if k in model.BOUNDS else 0.0, math.inf) for k in names}
    warns += bound_warnings(final, lower, {k: model.UNITS.get(k, "") for k in names},
                            {k: abs(start[k]) for k in names})
    return ModelIdentification(model, list(names), values, {k: float(v) for k, v in start.items()}, lf, oef, sig,
                               data, notes, warns)
