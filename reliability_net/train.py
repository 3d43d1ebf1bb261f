"""Training of reliability_net on simulated observations (reliability_net/dataset.py).

Loss: the Student-t negative log-likelihood of an observation's true reprojection error e (d
image axes, 2 mono, 4 with the right camera) under the robust scale sigma the net predicts:

  L = d/2 log sigma^2 + (nu + d)/2 log(1 + |e|^2 / (nu sigma^2))

The net learns a scale, not a good/bad label: its weight w = sigma_ref^2 / sigma^2 is what a
Gaussian factor with sigma_px / sqrt(w) needs to be the error's own sigma. Student-t rather than
Gaussian because the errors have a heavy tail (a KLT track that slides along an edge, marine
snow): a Gaussian fit would let those few inflate sigma for every similar-looking feature,
while the estimator's Huber loss already caps their pull.

The observations stream through a torchrl replay buffer (``ObservationReplay``: a
TensorDictReplayBuffer on LazyMemmapStorage or LazyTensorStorage with a PrioritizedSampler):
every collection round extends it, and minibatches are drawn with probability proportional to
(1 + |e| / 1 px)^alpha, so the large-error tail is seen more often; the sampler's importance
weights undo that bias in the loss (beta = 1), so the fit is still the NLL of the data.

The weight's scale (``calibrate_weight_scale``): the net's sigma is an absolute pixel scale,
but the estimator's configs were tuned with the hand-made weight's magnitudes (median 0.1-0.5,
the visual factors' sigma 1.4-3 x pixel_sigma_px, which also absorbs that the errors of one
track are correlated over frames and the smoother treats them as independent). sigma_ref is
therefore set so that the typical observation of each scene gets the hand-made weight's typical
value; the learned weight then changes the relative trust between observations and frames, not
the balance of vision against the IMU and pressure factors.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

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
    priority_alpha: float = 0.5  # replay sampling ~ (1 + |e| / 1 px)^alpha; 0 = uniform
    replay_capacity: int = 4_000_000  # observations the replay buffer holds (the oldest are overwritten)
    scale_to_handmade: bool = True  # sigma_ref from the hand-made weight's typical value (calibrate_weight_scale)


def student_t_nll(
    log_var: torch.Tensor, err2_px2: torch.Tensor, n_axes: torch.Tensor, nu: float, weight: torch.Tensor | None = None
) -> torch.Tensor:
    """Mean NLL (constants dropped; weighted mean with importance weights); err2_px2 is
    |e|^2 / d, so |e|^2 = d err2."""
    d = n_axes.to(log_var.dtype)
    sq = d * err2_px2
    # log1p(sq / (nu sigma^2)) as a softplus of logs: exp(log_var) overflows float32 (inf * 0 = NaN
    # in the gradient) where a rare, far-out evidence value drives log_var past 88.
    nll = 0.5 * d * log_var + 0.5 * (nu + d) * torch.nn.functional.softplus(torch.log(sq.clamp_min(1e-12) / nu) - log_var)
    return nll.mean() if weight is None else (weight * nll).sum() / weight.sum()


class ObservationReplay:
    """The training observations of every round, in a torchrl TensorDictReplayBuffer with a
    prioritized sampler (priority 1 + |e| / 1 px, so the large-error tail is drawn more often).
    ``scratch_dir``: memory-mapped storage there (runs beyond RAM); None: in memory."""

    def __init__(self, capacity: int, alpha: float, batch_size: int, seed: int, scratch_dir: Path | None = None):
        from torchrl.data import LazyMemmapStorage, LazyTensorStorage, PrioritizedSampler, TensorDictReplayBuffer

        if capacity < 1 or batch_size < 1 or alpha < 0:
            raise ValueError(f"replay: capacity {capacity}, batch_size {batch_size} must be >= 1, alpha {alpha} >= 0")
        storage = (
            LazyTensorStorage(capacity) if scratch_dir is None else LazyMemmapStorage(capacity, scratch_dir=str(scratch_dir), existsok=True)
        )
        self.buffer = TensorDictReplayBuffer(
            storage=storage,
            sampler=PrioritizedSampler(capacity, alpha=alpha, beta=1.0),
            priority_key="priority",
            batch_size=batch_size,
            generator=torch.Generator().manual_seed(seed),
        )

    def __len__(self) -> int:
        return len(self.buffer)

    def add(self, obs: Observations) -> None:
        from tensordict import TensorDict

        x, e2, d = _tensors(obs)
        self.buffer.extend(
            TensorDict({"evidence": x, "err2_px2": e2, "n_axes": d, "priority": 1.0 + torch.sqrt(e2)}, batch_size=[len(obs)])
        )

    def evidence(self) -> torch.Tensor:
        """Every stored observation's evidence (for the normalisation statistics)."""
        return self.buffer.storage[: len(self)]["evidence"]

    def median_err2(self) -> float:
        return float(self.buffer.storage[: len(self)]["err2_px2"].median())

    def sample(self):
        """A minibatch: evidence, err2_px2, n_axes and the importance weight."""
        b = self.buffer.sample()
        return b["evidence"], b["err2_px2"], b["n_axes"], b["priority_weight"].to(torch.float32)


def _tensors(obs: Observations) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    return (
        torch.from_numpy(obs.evidence.astype(np.float32)),
        torch.from_numpy(obs.err2_px2.astype(np.float32)),
        torch.from_numpy(obs.n_axes),
    )


def evaluate_nll(model: ReliabilityNet, obs: Observations, nu: float) -> float:
    x, e2, d = _tensors(obs)
    with torch.no_grad():
        return float(student_t_nll(model.log_variance(x)[:, 0], e2, d, nu))


def fit(train: Observations | ObservationReplay, val: Observations | None, o: TrainOptions, progress=None) -> tuple[ReliabilityNet, list]:
    """Trains a fresh net on the replay buffer's observations (Observations are put in a fresh
    in-memory one); an epoch is len / batch_size minibatches. Seeded: the same data and options
    give the same weights on one machine. Returns the net and per-epoch {epoch, train_nll, val_nll}."""
    torch.manual_seed(o.seed)
    replay = train
    if isinstance(train, Observations):
        replay = ObservationReplay(max(len(train), 1), o.priority_alpha, o.batch_size, o.seed)
        replay.add(train)
    model = ReliabilityNet(hidden=o.hidden, w_min=o.w_min, sigma_ref_px=o.sigma_ref_px)
    z = model.transform(replay.evidence())
    model.set_normalisation(z.mean(0), z.std(0))
    # Start at the training set's robust scale: the last layer's bias = log of median |e|^2 / d.
    with torch.no_grad():
        model.mlp[-1].bias.fill_(math.log(max(replay.median_err2(), 1e-4)))
    opt = torch.optim.AdamW(model.parameters(), lr=o.lr, weight_decay=o.weight_decay)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, T_max=max(o.epochs, 1))
    steps = max(1, math.ceil(len(replay) / o.batch_size))
    log = []
    for epoch in range(o.epochs):
        model.train()
        total = 0.0
        for _ in range(steps):
            x, e2, d, iw = replay.sample()
            loss = student_t_nll(model.log_variance(x)[:, 0], e2, d, o.nu, iw)
            opt.zero_grad()
            loss.backward()
            opt.step()
            total += loss.item()
        sched.step()
        model.eval()
        row = {
            "epoch": epoch + 1,
            "train_nll": total / steps,
            "val_nll": evaluate_nll(model, val, o.nu) if val is not None and len(val) else None,
        }
        log.append(row)
        if progress is not None:
            progress(row)
    return model.eval(), log


def calibrate_weight_scale(model: ReliabilityNet, handmade_runs: list[Observations]) -> float:
    """Sets sigma_ref so that each run's typical observation gets the hand-made weight's typical
    value: log sigma_ref^2 = mean over runs of [median log w_handmade + median log sigma^2]
    (medians, so the clamp at w_min and the tail do not move it). Runs collected with the
    hand-made weight (round 1). Returns sigma_ref in px."""
    parts = []
    for obs in handmade_runs:
        if len(obs) == 0:
            continue
        with torch.no_grad():
            log_var = model.log_variance(torch.from_numpy(obs.evidence.astype(np.float32)))[:, 0].numpy()
        parts.append(float(np.median(np.log(np.maximum(obs.weight, 1e-6)))) + float(np.median(log_var)))
    if not parts:
        raise ValueError("calibrate_weight_scale: no hand-made observations")
    log_ref = float(np.mean(parts))
    with torch.no_grad():
        model.log_var_ref.fill_(log_ref)
    model.sigma_ref_px = math.exp(0.5 * log_ref)
    return model.sigma_ref_px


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
        rows.append(
            {
                "n": int(m.sum()),
                "predicted_sigma_px": float(np.median(sigma_px[m])),
                "measured_robust_sigma_px": float(np.median(e) / 0.6745),
                "measured_rms_px": float(np.sqrt(np.mean(err2_px2[m]))),
            }
        )
    return rows


def plot_calibration(rows_by_set: dict[str, list[dict]], path) -> None:
    """Predicted sigma against measured error, binned, one line per data set (log-log PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker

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
    for axis in (ax.xaxis, ax.yaxis):  # plain numbers; minor labels of a narrow log range overlap
        axis.set_major_locator(matplotlib.ticker.LogLocator(subs=(1.0, 2.0, 5.0)))
        axis.set_major_formatter(matplotlib.ticker.FormatStrFormatter("%g"))
        axis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    ax.set_xlabel("predicted sigma, px (bin median)")
    ax.set_ylabel("measured error per axis, px")
    ax.set_title("reliability_net calibration (binned by prediction)")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
