"""Bounded nonlinear least squares of the medium per channel (casadi + IPOPT), multi-start,
with a Gauss-Newton covariance for the uncertainty.

Bounds: beta in [1e-3, 5] /m (> 0), 0 <= B <= 1, radiances J, L >= 0. The starts span beta over
two decades (the cost is not convex in beta: a shallow valley along J - B at small beta d).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from hybrid_vio.errors import InputError, RuntimeFailure
from hybrid_vio.medium.model import MODELS, PARAMS, ChannelFit, predict

BETA_BOUNDS = (1e-3, 5.0)
BETA_STARTS = (0.05, 0.2, 0.6, 1.5)


def _bounds(model: str) -> tuple[list[float], list[float]]:
    lo = {"J": 0.0, "B": 0.0, "L": 0.0}
    hi = {"J": 4.0, "B": 1.0, "L": 20.0}
    names = PARAMS[model]
    lb = [BETA_BOUNDS[0] if n.startswith("beta") else lo[n] for n in names]
    ub = [BETA_BOUNDS[1] if n.startswith("beta") else hi[n] for n in names]
    return lb, ub


def _starts(model: str, y: np.ndarray, d: np.ndarray) -> list[list[float]]:
    far = float(np.median(y[d >= np.quantile(d, 0.9)]))
    near = float(np.median(y[d <= np.quantile(d, 0.1)]))
    out = []
    for b in BETA_STARTS:
        base = {"J": max(near, 1e-3), "B": min(max(far, 1e-3), 1.0), "L": 0.1}
        out.append([b if n.startswith("beta") else base[n] for n in PARAMS[model]])
    return out


def binned(y: np.ndarray, d: np.ndarray, n_bins: int = 400) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Means of y and d in equal-count distance bins and the counts: for a model of d alone the
    count-weighted fit to bin means has the same minimiser as the fit to every pixel (up to the
    bins' distance spread, < 1 mm here), at a fraction of the cost."""
    order = np.argsort(d, kind="stable")
    parts = [p for p in np.array_split(order, min(n_bins, len(order))) if len(p)]
    return (
        np.array([y[p].mean() for p in parts]),
        np.array([d[p].mean() for p in parts]),
        np.array([len(p) for p in parts], dtype=np.float64),
    )


def fit_channel(model: str, y: np.ndarray, d: np.ndarray, weights: np.ndarray | None = None) -> ChannelFit:
    """Fit ``model`` to linear pixel values ``y`` at line-of-sight distances ``d`` (metres);
    ``weights``: per sample (e.g. the counts of :func:`binned`)."""
    if model not in MODELS:
        raise InputError(f"medium model {model!r} is not one of {MODELS}")
    y = np.asarray(y, dtype=np.float64).ravel()
    d = np.asarray(d, dtype=np.float64).ravel()
    ok = np.isfinite(y) & np.isfinite(d) & (d > 0)
    y, d = y[ok], d[ok]
    names = PARAMS[model]
    if len(y) < 4 * len(names):
        raise InputError(f"medium fit: {len(y)} valid (pixel, distance) pairs, need >= {4 * len(names)}")
    if np.ptp(d) < 0.1:
        raise InputError(f"medium fit: distances span {np.ptp(d):.3f} m, need >= 0.1 m to separate beta from B")
    w = np.ones_like(y) if weights is None else np.asarray(weights, dtype=np.float64).ravel()[ok]
    p = ca.SX.sym("p", len(names))
    r = (predict(model, p, ca.DM(d), ca) - ca.DM(y)) * ca.DM(np.sqrt(w))
    cost = 0.5 * ca.dot(r, r) / float(w.sum())
    solver = ca.nlpsol(
        "medium", "ipopt", {"x": p, "f": cost}, {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes", "ipopt.max_iter": 300}
    )
    lb, ub = _bounds(model)
    best = None
    for x0 in _starts(model, y, d):
        sol = solver(x0=x0, lbx=lb, ubx=ub)
        f = float(sol["f"])
        if best is None or f < best[0]:
            best = (f, np.array(sol["x"]).ravel())
    if best is None or not np.isfinite(best[0]):
        raise RuntimeFailure(f"medium fit ({model}): no start converged")
    x = best[1]
    # Gauss-Newton covariance s^2 (J^T J)^-1 with the samples (bins when binned) as the
    # observations and s^2 their residual variance: the misfit of the model (texture, lamps)
    # dominates the pixel noise, and pixels of a bin are not independent
    r_u = predict(model, p, ca.DM(d), ca) - ca.DM(y)
    res = np.array(ca.Function("r", [p], [r_u])(x)).ravel()
    jac = np.array(ca.Function("j", [p], [ca.jacobian(r_u, p)])(x))
    s2 = float(res @ res) / max(len(y) - len(names), 1)
    cov = s2 * np.linalg.pinv(jac.T @ jac)
    sig = np.sqrt(np.clip(np.diag(cov), 0, None))
    rms = float(np.sqrt(np.average((predict(model, x, d) - y) ** 2, weights=w)))
    return ChannelFit(model, {n: float(v) for n, v in zip(names, x)}, {n: float(v) for n, v in zip(names, sig)}, rms, int(w.sum()))


def fit_pixels(model: str, y: np.ndarray, d: np.ndarray) -> ChannelFit:
    """:func:`fit_channel` on distance-binned means of every valid pixel; the reported RMS is
    that of the pixels themselves (texture included), not of the bin means."""
    y = np.asarray(y, dtype=np.float64).ravel()
    d = np.asarray(d, dtype=np.float64).ravel()
    ok = np.isfinite(y) & np.isfinite(d) & (d > 0)
    if model == "seathru":
        f = fit_seathru_channel(y[ok], d[ok])
    else:
        f = fit_channel(model, *binned(y[ok], d[ok]))
    p = [f.params[n] for n in PARAMS[f.model]]
    f.rms = float(np.sqrt(np.mean((predict(f.model, p, d[ok]) - y[ok]) ** 2)))
    return f


def backscatter_samples(
    y: np.ndarray, d: np.ndarray, n_bins: int = 24, pct: float = 1.0, min_per_bin: int = 30
) -> tuple[np.ndarray, np.ndarray]:
    """Sea-thru's dark-pixel prior: per distance bin, the pixels at or below the ``pct``
    percentile, whose direct signal is close to zero (dark objects and shadows), so what they
    show is backscatter. Returns (values, distances) of those pixels."""
    edges = np.quantile(d, np.linspace(0, 1, n_bins + 1))
    ys, ds = [], []
    for a, b in zip(edges[:-1], edges[1:]):
        m = (d >= a) & (d <= b)
        if m.sum() < min_per_bin:
            continue
        thr = np.percentile(y[m], pct)
        sel = m & (y <= thr)
        ys.append(y[sel])
        ds.append(d[sel])
    if not ys:
        raise InputError("medium fit: no distance bin has enough pixels for the dark-pixel backscatter")
    return np.concatenate(ys), np.concatenate(ds)


def fit_seathru_channel(y: np.ndarray, d: np.ndarray) -> ChannelFit:
    """Sea-thru's two-stage fit: B and beta_B from the dark pixels (backscatter with a small
    residual direct signal, the ``seathru`` model itself), then beta_D and J from all pixels
    with B, beta_B held (the direct signal = pixel - backscatter)."""
    yb, db = backscatter_samples(y, d)
    back = fit_channel("seathru", *binned(yb, db, 64))
    B, bB = back.params["B"], back.params["beta_B_per_m"]
    direct = y - B * (1 - np.exp(-bB * d))
    df = fit_channel("direct", *binned(direct, d))
    params = {"J": df.params["J"], "beta_D_per_m": df.params["beta_per_m"], "B": B, "beta_B_per_m": bB}
    sig = {"J": df.sigma["J"], "beta_D_per_m": df.sigma["beta_per_m"], "B": back.sigma["B"], "beta_B_per_m": back.sigma["beta_B_per_m"]}
    rms = float(np.sqrt(np.nanmean((predict("seathru", [params[n] for n in PARAMS["seathru"]], d) - y) ** 2)))
    return ChannelFit("seathru", params, sig, rms, int(np.isfinite(y).sum()))
