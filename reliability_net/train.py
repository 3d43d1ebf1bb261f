"""Training of reliability_net on simulated observations (reliability_net/dataset.py).

Loss: the Student-t negative log-likelihood of an observation's true reprojection error e (d
image axes, 2 mono, 4 with the right camera) under the robust scale sigma the net predicts:

  L = d/2 log sigma^2 + (nu + d)/2 log(1 + |e|^2 / (nu sigma^2))

The net learns a scale, not a good/bad label: its weight w = sigma_ref^2 / sigma^2 is what a
Gaussian factor with sigma_px / sqrt(w) needs to be the error's own sigma. Student-t rather than
Gaussian because the errors have a heavy tail (a KLT track that slides along an edge, marine
snow): a Gaussian fit would let those few inflate sigma for every similar-looking feature,
while the estimator's Huber loss already caps their pull.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch

from reliability_net.dataset import Observations
from reliability_net.model import ReliabilityNet


@dataclass(frozen=True)
class TrainOptions:
    hidden: int = 32
    w_min: float = 0.05
    sigma_ref_px: float = 1.0
    nu: float = 4.0  # Student-t degrees of freedom
    epochs: int = 30
    batch_size: int = 4096
    lr: float = 3e-3
    weight_decay: float = 1e-4
    seed: int = 0


def student_t_nll(log_var: torch.Tensor, err2_px2: torch.Tensor, n_axes: torch.Tensor, nu: float) -> torch.Tensor:
    """Mean NLL (constants dropped); err2_px2 is |e|^2 / d, so |e|^2 = d err2."""
    d = n_axes.to(log_var.dtype)
    sq = d * err2_px2
    return (0.5 * d * log_var + 0.5 * (nu + d) * torch.log1p(sq / (nu * torch.exp(log_var)))).mean()


def _tensors(obs: Observations) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    return (torch.from_numpy(obs.evidence.astype(np.float32)), torch.from_numpy(obs.err2_px2.astype(np.float32)),
            torch.from_numpy(obs.n_axes))


def evaluate_nll(model: ReliabilityNet, obs: Observations, nu: float) -> float:
    x, e2, d = _tensors(obs)
    with torch.no_grad():
        return float(student_t_nll(model.log_variance(x)[:, 0], e2, d, nu))


def fit(train: Observations, val: Observations | None, o: TrainOptions, progress=None) -> tuple[ReliabilityNet, list]:
    """Trains a fresh net (seeded: the same data and options give the same weights on one
    machine). Returns the net and per-epoch {epoch, train_nll, val_nll}."""
    torch.manual_seed(o.seed)
    gen = torch.Generator().manual_seed(o.seed)
    model = ReliabilityNet(hidden=o.hidden, w_min=o.w_min, sigma_ref_px=o.sigma_ref_px)
    x, e2, d = _tensors(train)
    z = model.transform(x)
    model.set_normalisation(z.mean(0), z.std(0))
    # Start at the training set's robust scale: the last layer's bias = log of median |e|^2 / d.
    with torch.no_grad():
        model.mlp[-1].bias.fill_(math.log(max(float(e2.median()), 1e-4)))
    opt = torch.optim.AdamW(model.parameters(), lr=o.lr, weight_decay=o.weight_decay)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, T_max=max(o.epochs, 1))
    log = []
    for epoch in range(o.epochs):
        model.train()
        perm = torch.randperm(len(x), generator=gen)
        total, n = 0.0, 0
        for i in range(0, len(x), o.batch_size):
            idx = perm[i:i + o.batch_size]
            loss = student_t_nll(model.log_variance(x[idx])[:, 0], e2[idx], d[idx], o.nu)
            opt.zero_grad()
            loss.backward()
            opt.step()
            total += loss.item() * len(idx)
            n += len(idx)
        sched.step()
        model.eval()
        row = {"epoch": epoch + 1, "train_nll": total / max(n, 1),
               "val_nll": evaluate_nll(model, val, o.nu) if val is not None and len(val) else None}
        log.append(row)
        if progress is not None:
            progress(row)
    return model.eval(), log


def spearman(a: np.ndarray, b: np.ndarray) -> float:
    """Spearman's rho (scipy), NaN for fewer than 3 pairs."""
    from scipy.stats import spearmanr

    if len(a) < 3:
        return float("nan")
    return float(spearmanr(a, b).statistic)


def predicted_sigma_px(model: ReliabilityNet, evidence: np.ndarray) -> np.ndarray:
    with torch.no_grad():
        return np.exp(0.5 * model.log_variance(torch.from_numpy(evidence.astype(np.float32)))[:, 0].numpy())


def learned_weight(model: ReliabilityNet, evidence: np.ndarray) -> np.ndarray:
    with torch.no_grad():
        return model(torch.from_numpy(evidence.astype(np.float32)))[:, 0].numpy()


def calibration_bins(sigma_px: np.ndarray, err2_px2: np.ndarray, n_bins: int = 12) -> list[dict]:
    """Observations binned by predicted sigma (quantiles): per bin the median predicted sigma and
    the measured robust sigma (median |e| per axis / 0.6745, the Gaussian MAD) and RMS."""
    edges = np.unique(np.quantile(sigma_px, np.linspace(0, 1, n_bins + 1)))
    rows = []
    for lo, hi in zip(edges[:-1], edges[1:]):
        m = (sigma_px >= lo) & (sigma_px <= hi)
        if m.sum() < 10:
            continue
        e = np.sqrt(err2_px2[m])
        rows.append({"n": int(m.sum()), "predicted_sigma_px": float(np.median(sigma_px[m])),
                     "measured_robust_sigma_px": float(np.median(e) / 0.6745), "measured_rms_px": float(np.sqrt(np.mean(err2_px2[m])))})
    return rows


def plot_calibration(rows_by_set: dict[str, list[dict]], path) -> None:
    """Predicted sigma against measured error, binned, one line per data set (log-log PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5.5, 4.5), dpi=110)
    lo, hi = 1e9, 0.0
    for name, rows in rows_by_set.items():
        p = [r["predicted_sigma_px"] for r in rows]
        ax.plot(p, [r["measured_robust_sigma_px"] for r in rows], "o-", label=f"{name}: robust (MAD) sigma")
        ax.plot(p, [r["measured_rms_px"] for r in rows], "x:", label=f"{name}: RMS")
        lo, hi = min([lo, *p]), max([hi, *p])
    ax.plot([lo, hi], [lo, hi], "k--", lw=1, label="ideal")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("predicted sigma, px (bin median)")
    ax.set_ylabel("measured error per axis, px")
    ax.set_title("reliability_net calibration (binned by prediction)")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
