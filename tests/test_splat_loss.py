"""The M10 loss's SSIM equals kornia's (11-tap Gaussian window, sigma 1.5, 'same' padding)."""

from __future__ import annotations

import kornia
import torch

from hybrid_vio.splat.loss import loss_m10, ssim_map


def test_ssim_matches_kornia():
    g = torch.Generator().manual_seed(0)
    a = torch.rand(1, 3, 40, 52, generator=g, dtype=torch.float64)
    b = (a + 0.1 * torch.randn(1, 3, 40, 52, generator=g, dtype=torch.float64)).clamp(0, 1)
    ref = kornia.metrics.ssim(a, b, window_size=11, padding="same")
    assert torch.allclose(ssim_map(a, b), ref, atol=1e-10)


def test_loss_is_zero_for_equal_images_and_grows():
    g = torch.Generator().manual_seed(1)
    a = torch.rand(30, 30, 3, generator=g, dtype=torch.float64)
    assert float(loss_m10(a, a)) < 1e-9
    assert float(loss_m10(a, (a + 0.05).clamp(0, 1))) > float(loss_m10(a, (a + 0.01).clamp(0, 1))) > 0
