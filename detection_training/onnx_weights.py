"""Weights of an exported detector (ONNX) back into the torch model, to fine-tune from it.

The export folds each BatchNorm into the convolution before it (eval mode), so the ONNX holds
fused weights only. They are loaded as the convolution's weights with a BatchNorm that passes
them through unchanged; ``calibrate_batchnorm`` then gives every BatchNorm the per-channel
mean and variance of its input on real images while keeping its eval output the same, so
that training-mode BatchNorm (batch statistics) starts close to the exported network.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch
from torch import nn

from hybrid_vio.errors import ModelError


def _convs_in_call_order(model: nn.Module, input_hw: tuple[int, int]) -> list[tuple[nn.Conv2d, nn.Module | None]]:
    """Every Conv2d with the BatchNorm that follows it (None if none), in forward order."""
    bn_after = {}
    for mod in model.modules():
        if isinstance(mod, nn.Sequential):
            kids = list(mod)
            for a, b in zip(kids, kids[1:]):
                if isinstance(a, nn.Conv2d) and isinstance(b, nn.BatchNorm2d):
                    bn_after[a] = b
    order: list[nn.Conv2d] = []
    hooks = [m.register_forward_hook(lambda m, i, o: order.append(m)) for m in model.modules() if isinstance(m, nn.Conv2d)]
    try:
        with torch.no_grad():
            model.eval()(torch.zeros(1, 3, *input_hw))
    finally:
        for h in hooks:
            h.remove()
    return [(c, bn_after.get(c)) for c in order]


def _onnx_convs(path: Path) -> list[tuple[str, np.ndarray, np.ndarray | None]]:
    """(node name, weight, bias) of every Conv node of the graph, in graph order."""
    import onnx
    from onnx import numpy_helper

    try:
        graph = onnx.load(str(path)).graph
    except Exception as exc:  # onnx raises DecodeError, OSError ...
        raise ModelError(f"{path}: not a readable ONNX model ({type(exc).__name__}: {exc})") from None
    inits = {i.name: numpy_helper.to_array(i) for i in graph.initializer}
    convs = []
    for node in graph.node:
        if node.op_type == "Conv":
            w = inits.get(node.input[1])
            b = inits.get(node.input[2]) if len(node.input) > 2 else None
            if w is None:
                raise ModelError(f"{path}: Conv node '{node.name}' has no constant weight")
            convs.append((node.name, w, b))
    return convs


@torch.no_grad()
def load_onnx_weights(model: nn.Module, path: str | Path, input_hw: tuple[int, int]) -> None:
    """Copies the fused weights of ``path`` into ``model`` (same architecture as the export)."""
    path = Path(path)
    ours, theirs = _convs_in_call_order(model, input_hw), _onnx_convs(path)
    if len(ours) != len(theirs):
        raise ModelError(
            f"{path}: {len(theirs)} Conv nodes, the configured model has {len(ours)} convolutions "
            f"(model.widths/depths/fpn_channels must be those of the export)"
        )
    for k, ((conv, bn), (name, w, b)) in enumerate(zip(ours, theirs)):
        if tuple(conv.weight.shape) != w.shape:
            raise ModelError(
                f"{path}: Conv node {k} ('{name}') weight {list(w.shape)} does not fit the model's "
                f"convolution {k} {list(conv.weight.shape)}"
            )
        conv.weight.copy_(torch.from_numpy(np.array(w)))
        bias = torch.from_numpy(np.array(b)) if b is not None else torch.zeros(w.shape[0])
        if bn is None:
            if conv.bias is None:
                raise ModelError(f"{path}: Conv node {k} ('{name}') has a bias the model's convolution lacks")
            conv.bias.copy_(bias)
        else:  # pass-through BatchNorm: (x - 0) / sqrt(1 - eps + eps) * 1 + bias
            bn.running_mean.zero_()
            bn.running_var.fill_(1.0 - bn.eps)
            bn.weight.fill_(1.0)
            bn.bias.copy_(bias)


@torch.no_grad()
def calibrate_batchnorm(model: nn.Module, images: torch.Tensor) -> None:
    """Sets each BatchNorm's running statistics to those of its input on ``images`` and its
    affine terms so that its eval output is unchanged (only the train-mode start moves)."""
    stats: dict[nn.BatchNorm2d, tuple[torch.Tensor, torch.Tensor]] = {}

    def grab(mod, inputs, _out):
        x = inputs[0]
        stats[mod] = (x.mean(dim=(0, 2, 3)), x.var(dim=(0, 2, 3), unbiased=False))

    bns = [m for m in model.modules() if isinstance(m, nn.BatchNorm2d)]
    hooks = [m.register_forward_hook(grab) for m in bns]
    try:
        model.eval()(images)
    finally:
        for h in hooks:
            h.remove()
    for bn in bns:
        mean, var = stats[bn]
        old_scale = bn.weight / torch.sqrt(bn.running_var + bn.eps)
        old_shift = bn.bias - bn.running_mean * old_scale
        bn.running_mean.copy_(mean)
        bn.running_var.copy_(var)
        std = torch.sqrt(var + bn.eps)
        bn.weight.copy_(old_scale * std)  # y = (x - mean) / std * w + b == old_scale * x + old_shift
        bn.bias.copy_(old_shift + old_scale * mean)


@torch.no_grad()
def fold_batchnorm(model: nn.Module, input_hw: tuple[int, int]) -> None:
    """Folds each BatchNorm's eval transform into its convolution, leaving a pass-through
    BatchNorm: the form ``load_onnx_weights`` gives, eval output unchanged."""
    for conv, bn in _convs_in_call_order(model, input_hw):
        if bn is None:
            continue
        scale = bn.weight / torch.sqrt(bn.running_var + bn.eps)
        conv.weight.mul_(scale.view(-1, 1, 1, 1))
        bn.bias.copy_(bn.bias - bn.running_mean * scale)
        bn.running_mean.zero_()
        bn.running_var.fill_(1.0 - bn.eps)
        bn.weight.fill_(1.0)


@torch.no_grad()
def blend_with_onnx(model: nn.Module, path: str | Path, input_hw: tuple[int, int], weight_onnx: float) -> None:
    """Weight-space blend (WiSE-FT): ``model`` becomes (1 - w) * model + w * the ONNX's weights,
    both in folded form (the fine-tuned model and the network it was fine-tuned from)."""
    if not 0.0 <= weight_onnx <= 1.0:
        raise ModelError(f"blend weight {weight_onnx} must be within 0..1")
    import copy

    fold_batchnorm(model, input_hw)
    other = copy.deepcopy(model)
    load_onnx_weights(other, path, input_hw)
    theirs = other.state_dict()
    for k, v in model.state_dict().items():
        if v.dtype.is_floating_point:
            v.mul_(1.0 - weight_onnx).add_(theirs[k], alpha=weight_onnx)
