"""The species detector: a small anchor-free one-stage network (FCOS-like).

Backbone of residual 3x3 blocks (strides 4..32), a top-down FPN at strides 8/16/32, and a
decoupled head per level predicting class logits, centre-ness logit and box side distances.
``forward`` returns one tensor ``[B, N, 4 + 1 + C]`` over all points of all levels (level
order 8, 16, 32; row-major inside a level): ``l, t, r, b`` distances in input pixels, the
centre-ness logit and the class logits. Decoding (points, sigmoid, NMS) is outside the graph:
in C++ at run time (runtime_cpp/src/perception/detector.cpp) and in detection_training/decode.py.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

STRIDES = (8, 16, 32)


def conv_bn(c_in: int, c_out: int, k: int = 3, s: int = 1) -> nn.Sequential:
    return nn.Sequential(nn.Conv2d(c_in, c_out, k, s, k // 2, bias=False), nn.BatchNorm2d(c_out), nn.ReLU(inplace=True))


class ResBlock(nn.Module):
    def __init__(self, c: int) -> None:
        super().__init__()
        self.a = conv_bn(c, c)
        self.b = nn.Sequential(nn.Conv2d(c, c, 3, 1, 1, bias=False), nn.BatchNorm2d(c))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return F.relu(x + self.b(self.a(x)))


class Head(nn.Module):
    def __init__(self, c: int, num_classes: int, stride: int) -> None:
        super().__init__()
        self.cls_branch = conv_bn(c, c)
        self.reg_branch = conv_bn(c, c)
        self.cls = nn.Conv2d(c, num_classes, 1)
        self.reg = nn.Conv2d(c, 4, 1)
        self.ctr = nn.Conv2d(c, 1, 1)
        self.stride = stride
        nn.init.constant_(self.cls.bias, -4.6)  # prior 0.01: focal loss starts stable
        nn.init.constant_(self.reg.bias, 0.0)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        c = self.cls_branch(x)
        r = self.reg_branch(x)
        # exp keeps distances positive; scaled by the stride so one bias suits every level
        dist = torch.exp(self.reg(r).clamp(max=8.0)) * float(self.stride)
        out = torch.cat([dist, self.ctr(r), self.cls(c)], dim=1)  # [B, 5 + C, H, W]
        return out.flatten(2).transpose(1, 2)  # [B, H*W, 5 + C]


class Detector(nn.Module):
    def __init__(self, num_classes: int, widths=(16, 32, 64, 128, 192), depths=(1, 2, 2, 1), fpn_channels: int = 64) -> None:
        super().__init__()
        w = list(widths)
        self.num_classes = num_classes
        self.stem = nn.Sequential(conv_bn(3, w[0], 3, 2))  # s2
        stages = []
        for i in range(4):  # s4, s8, s16, s32
            layers = [conv_bn(w[i], w[i + 1], 3, 2)] + [ResBlock(w[i + 1]) for _ in range(depths[i])]
            stages.append(nn.Sequential(*layers))
        self.stages = nn.ModuleList(stages)
        f = fpn_channels
        self.lateral = nn.ModuleList([nn.Conv2d(w[k], f, 1) for k in (2, 3, 4)])
        self.smooth = nn.ModuleList([conv_bn(f, f) for _ in range(3)])
        self.heads = nn.ModuleList([Head(f, num_classes, s) for s in STRIDES])

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        x = self.stem(x)
        feats = []
        for i, stage in enumerate(self.stages):
            x = stage(x)
            if i >= 1:
                feats.append(x)  # s8, s16, s32
        p5 = self.lateral[2](feats[2])
        p4 = self.lateral[1](feats[1]) + F.interpolate(p5, size=feats[1].shape[-2:], mode="nearest")
        p3 = self.lateral[0](feats[0]) + F.interpolate(p4, size=feats[0].shape[-2:], mode="nearest")
        outs = [head(smooth(p)) for head, smooth, p in zip(self.heads, self.smooth, (p3, p4, p5))]
        return torch.cat(outs, dim=1)


def points(input_h: int, input_w: int) -> tuple[torch.Tensor, torch.Tensor]:
    """Centres (x, y) in input pixels of every output row, and each row's stride."""
    pts, strides = [], []
    for s in STRIDES:
        h, w = input_h // s, input_w // s
        ys, xs = torch.meshgrid(torch.arange(h), torch.arange(w), indexing="ij")
        pts.append(torch.stack([xs.reshape(-1), ys.reshape(-1)], 1).float() * s + s / 2)
        strides.append(torch.full((h * w,), float(s)))
    return torch.cat(pts), torch.cat(strides)


def build_detector(cfg_model, num_classes: int) -> Detector:
    return Detector(num_classes, cfg_model.widths, cfg_model.depths, cfg_model.fpn_channels)


def count_parameters(model: nn.Module) -> int:
    return sum(p.numel() for p in model.parameters())
