"""Underwater-aware photometric augmentation on a batch (kornia): colour cast, haze, blur, noise."""

from __future__ import annotations

import kornia
import kornia.augmentation as K
import torch


class UnderwaterAugment(torch.nn.Module):
    """Works on float RGB in [0, 1], [B, 3, H, W]; uses torch's global RNG (seeded per epoch)."""

    def __init__(self, aug) -> None:
        super().__init__()
        self.aug = aug
        self.blur = K.RandomGaussianBlur((5, 5), (0.1, 1.5), p=aug.blur)
        self.noise = K.RandomGaussianNoise(mean=0.0, std=aug.noise_std, p=aug.noise)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        b = x.shape[0]
        # colour cast: water absorbs red first; random per-channel gains, red the most variable
        cast = torch.rand(b, 1, 1, 1) < self.aug.colour_cast
        gains = torch.stack(
            [torch.empty(b).uniform_(0.6, 1.2), torch.empty(b).uniform_(0.85, 1.15), torch.empty(b).uniform_(0.85, 1.15)], 1
        ).view(b, 3, 1, 1)
        x = torch.where(cast, x * gains, x)
        # haze / turbidity: blend towards a green-blue water colour
        hazy = torch.rand(b, 1, 1, 1) < self.aug.haze
        t = torch.empty(b, 1, 1, 1).uniform_(0.0, self.aug.haze_max)
        water = torch.stack(
            [torch.empty(b).uniform_(0.05, 0.3), torch.empty(b).uniform_(0.4, 0.7), torch.empty(b).uniform_(0.35, 0.65)], 1
        ).view(b, 3, 1, 1)
        x = torch.where(hazy, x * (1 - t) + water * t, x)
        # brightness / contrast / saturation jitter (cheap tensor ops; the per-channel gains above
        # already shift the hue the way water does)
        jit = (torch.rand(b, 1, 1, 1) < self.aug.colour_cast).float()
        bright = 1 + jit * torch.empty(b, 1, 1, 1).uniform_(-0.3, 0.3)
        contrast = 1 + jit * torch.empty(b, 1, 1, 1).uniform_(-0.3, 0.3)
        sat = 1 + jit * torch.empty(b, 1, 1, 1).uniform_(-0.4, 0.4)
        x = x.clamp(0, 1) * bright
        mean = x.mean(dim=(1, 2, 3), keepdim=True)
        x = (x - mean) * contrast + mean
        gray = kornia.color.rgb_to_grayscale(x.clamp(0, 1))
        x = gray + (x - gray) * sat
        x = self.blur(x)
        x = self.noise(x)
        return x.clamp(0, 1)
