"""The reliability network: per-feature evidence -> weight w in [w_min, 1] (method.md M3).

Input: one row per feature observation, the evidence the C++ front-end measures, in the order
of ``EVIDENCE_FEATURES`` (the ONNX contract carries this list, so the runtime can check it).
The runtime feeds raw evidence; the graph itself maps it to log1p(max(x, 0)) and standardises
that with the training set's mean/std (buffers exported with it), since the residual-like
features (fb_error_px, reprojection_rms_px) and gradient_snr span decades.

What it learns (reliability_net/train.py): the robust scale sigma of the observation's true
reprojection error, as log sigma^2 (px^2), by the Student-t negative log-likelihood. The weight
is the inverse variance relative to the estimator's pixel sigma, w = sigma_ref^2 / sigma^2,
clamped to [w_min, 1]: the visual factor's sigma_px / sqrt(w) is then the predicted sigma
(runtime_cpp/src/backend/vio_estimator.cpp pixelNoise).
"""

from __future__ import annotations

import math

import torch
from torch import nn

# Evidence per observation, raw units; order is part of the model contract.
EVIDENCE_FEATURES: tuple[str, ...] = (
    "rms_contrast",  # patch intensity std / mean, unitless
    "gradient_snr",  # patch gradient energy / image noise level, unitless
    "fb_error_px",  # forward-backward KLT error ("perceptual asymmetry"), px
    "track_length",  # frames the track has lived
    "stereo_residual_px",  # left-right epipolar residual, px (0 for mono)
    "reprojection_rms_px",  # history of reprojection residuals of the landmark, px
    "patch_mean",  # mean patch intensity, 0..1
    "patch_saturation",  # fraction of saturated patch pixels, 0..1
)


class ReliabilityNet(nn.Module):
    """A small MLP (~1.4 k parameters) that trains in seconds on a CPU."""

    def __init__(self, hidden: int = 32, w_min: float = 0.05, sigma_ref_px: float = 1.0) -> None:
        super().__init__()
        n = len(EVIDENCE_FEATURES)
        if not 0.0 < w_min < 1.0:
            raise ValueError(f"w_min must be in (0, 1), got {w_min}")
        if not sigma_ref_px > 0.0:
            raise ValueError(f"sigma_ref_px must be positive, got {sigma_ref_px}")
        self.w_min = w_min
        self.sigma_ref_px = sigma_ref_px
        self.register_buffer("feature_mean", torch.zeros(n))
        self.register_buffer("feature_std", torch.ones(n))
        self.register_buffer("log_var_ref", torch.tensor(2.0 * math.log(sigma_ref_px)))
        self.mlp = nn.Sequential(nn.Linear(n, hidden), nn.SiLU(), nn.Linear(hidden, hidden), nn.SiLU(), nn.Linear(hidden, 1))

    @staticmethod
    def transform(evidence: torch.Tensor) -> torch.Tensor:
        """The per-feature map before standardisation (all evidence is >= 0 by definition)."""
        return torch.log1p(evidence.clamp_min(0.0))

    def set_normalisation(self, mean: torch.Tensor, std: torch.Tensor) -> None:
        """Stores the statistics of transform(evidence) on the training set (std floored)."""
        self.feature_mean.copy_(mean)
        self.feature_std.copy_(std.clamp_min(1e-6))

    def log_variance(self, evidence: torch.Tensor) -> torch.Tensor:
        """evidence [N, F] raw -> log sigma^2 [N, 1], sigma in pixels."""
        x = (self.transform(evidence) - self.feature_mean) / self.feature_std
        return self.mlp(x)

    def forward(self, evidence: torch.Tensor) -> torch.Tensor:
        """evidence [N, F] raw -> weight [N, 1] = clamp(sigma_ref^2 / sigma^2, w_min, 1)."""
        return torch.exp(self.log_var_ref - self.log_variance(evidence)).clamp(self.w_min, 1.0)
