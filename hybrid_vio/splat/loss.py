"""The training loss M10: (1 - lambda) L1 + lambda (1 - SSIM), lambda = 0.5, with SSIM over an
11-tap Gaussian window (sigma 1.5) and reflect padding: kornia.metrics.ssim(..., padding="same")
is the reference (tests/test_splat_loss.py)."""

from __future__ import annotations

import torch
import torch.nn.functional as F

LAMBDA = 0.5
WINDOW = 11
SIGMA = 1.5


def _window(dtype) -> torch.Tensor:
    x = torch.arange(WINDOW, dtype=dtype) - WINDOW // 2
    g = torch.exp(-(x**2) / (2 * SIGMA**2))
    return g / g.sum()


def _blur(x: torch.Tensor) -> torch.Tensor:
    """Separable Gaussian blur of [B, C, H, W] with reflect padding."""
    g = _window(x.dtype)
    C = x.shape[1]
    x = F.pad(x, (WINDOW // 2,) * 4, mode="reflect")
    x = F.conv2d(x, g.view(1, 1, 1, -1).repeat(C, 1, 1, 1), groups=C)
    return F.conv2d(x, g.view(1, 1, -1, 1).repeat(C, 1, 1, 1), groups=C)


def ssim_map(a: torch.Tensor, b: torch.Tensor, max_val: float = 1.0, eps: float = 1e-12) -> torch.Tensor:
    """Per-pixel SSIM of [B, C, H, W] images."""
    c1, c2 = (0.01 * max_val) ** 2, (0.03 * max_val) ** 2
    mu_a, mu_b = _blur(a), _blur(b)
    s_aa = _blur(a * a) - mu_a**2
    s_bb = _blur(b * b) - mu_b**2
    s_ab = _blur(a * b) - mu_a * mu_b
    num = (2 * mu_a * mu_b + c1) * (2 * s_ab + c2)
    den = (mu_a**2 + mu_b**2 + c1) * (s_aa + s_bb + c2)
    return num / (den + eps)


def loss_m10(render_hwc: torch.Tensor, target_hwc: torch.Tensor, mask_hw: torch.Tensor | None = None) -> torch.Tensor:
    """M10 on [H, W, 3] images; ``mask_hw`` restricts both terms to valid pixels."""
    a = render_hwc.permute(2, 0, 1)[None]
    b = target_hwc.permute(2, 0, 1)[None]
    l1 = (a - b).abs().mean(1)[0]
    s = ssim_map(a, b).mean(1)[0]
    if mask_hw is not None:
        w = mask_hw.to(a.dtype)
        n = w.sum().clamp(min=1)
        return (1 - LAMBDA) * (l1 * w).sum() / n + LAMBDA * (1 - (s * w).sum() / n)
    return (1 - LAMBDA) * l1.mean() + LAMBDA * (1 - s.mean())
