"""The reliability network: per-feature evidence -> weight w in [w_min, 1] (method.md M3).

Input: one row per feature observation, the evidence the C++ front-end measures, in the order
of ``EVIDENCE_FEATURES`` (the ONNX contract carries this list, so the runtime can check it).
The network sees standardised features (mean/std stored as buffers and exported with it), so
the runtime feeds raw evidence.
"""

from __future__ import annotations

import torch
from torch import nn

# Evidence per observation, raw units; order is part of the model contract.
EVIDENCE_FEATURES: tuple[str, ...] = (
    "rms_contrast",          # patch intensity std / mean, unitless
    "gradient_snr",          # patch gradient energy / image noise level, unitless
    "fb_error_px",           # forward-backward KLT error ("perceptual asymmetry"), px
    "track_length",          # frames the track has lived
    "stereo_residual_px",    # left-right epipolar residual, px (0 for mono)
    "reprojection_rms_px",   # history of reprojection residuals of the landmark, px
    "patch_mean",            # mean patch intensity, 0..1
    "patch_saturation",      # fraction of saturated patch pixels, 0..1
)


class ReliabilityNet(nn.Module):
    """A small MLP; ~1.4 k parameters so it trains in seconds on a CPU."""

    def __init__(self, hidden: int = 32, w_min: float = 0.05) -> None:
        super().__init__()
        n = len(EVIDENCE_FEATURES)
        if not 0.0 < w_min < 1.0:
            raise ValueError(f"w_min must be in (0, 1), got {w_min}")
        self.w_min = w_min
        self.register_buffer("feature_mean", torch.zeros(n))
        self.register_buffer("feature_std", torch.ones(n))
        self.mlp = nn.Sequential(
            nn.Linear(n, hidden), nn.SiLU(), nn.Linear(hidden, hidden), nn.SiLU(), nn.Linear(hidden, 1)
        )

    def set_normalisation(self, mean: torch.Tensor, std: torch.Tensor) -> None:
        """Stores the training set's feature statistics (std floored to avoid division by 0)."""
        self.feature_mean.copy_(mean)
        self.feature_std.copy_(std.clamp_min(1e-6))

    def forward(self, evidence: torch.Tensor) -> torch.Tensor:
        """evidence [N, F] raw -> weight [N, 1] in [w_min, 1]."""
        x = (evidence - self.feature_mean) / self.feature_std
        return self.w_min + (1.0 - self.w_min) * torch.sigmoid(self.mlp(x))
