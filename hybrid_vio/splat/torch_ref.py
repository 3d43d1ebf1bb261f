"""The pure-torch twin of the C++ rasteriser (runtime_cpp/src/splat/rasterizer.cpp): the same
maths written densely (every pixel against every Gaussian), with the same culling, tile
rectangles, alpha thresholds and early termination, so autograd through it is the reference
for the hand-written backward. O(pixels x Gaussians): small scenes only."""

from __future__ import annotations

import math

import torch

from hybrid_vio.splat.camera import PinholeCamera

TILE = 16
NEAR_Z = 0.01
ALPHA_MIN = 1.0 / 255.0
ALPHA_MAX = 0.99
T_MIN = 1e-4
DILATION = 0.3


def quat_to_rot(q: torch.Tensor) -> torch.Tensor:
    """[N, 4] wxyz (any norm) -> [N, 3, 3]."""
    q = q / q.norm(dim=1, keepdim=True)
    w, x, y, z = q.unbind(1)
    rows = [
        1 - 2 * (y * y + z * z),
        2 * (x * y - w * z),
        2 * (x * z + w * y),
        2 * (x * y + w * z),
        1 - 2 * (x * x + z * z),
        2 * (y * z - w * x),
        2 * (x * z - w * y),
        2 * (y * z + w * x),
        1 - 2 * (x * x + y * y),
    ]
    return torch.stack(rows, 1).reshape(-1, 3, 3)


def project(p: dict, cam: PinholeCamera):
    """Per Gaussian: pixel mean [N, 2], conic (a, b, c) [N, 3], depth [N], and (no grad) the
    kept mask and the tile rectangle [N, 4] (x0, x1, y0, y1)."""
    dt = p["means"].dtype
    R = torch.as_tensor(cam.R_cw, dtype=dt)
    t = torch.as_tensor(cam.t_cw, dtype=dt)
    pc = p["means"] @ R.T + t
    x, y, z = pc.unbind(1)
    zs = torch.where(z > NEAR_Z, z, torch.ones_like(z))
    M = quat_to_rot(p["quats"]) * torch.exp(p["log_scales"])[:, None, :]
    Sigma = M @ M.transpose(1, 2)
    zero = torch.zeros_like(zs)
    J = torch.stack([cam.fx / zs, zero, -cam.fx * x / zs**2, zero, cam.fy / zs, -cam.fy * y / zs**2], 1).reshape(-1, 2, 3)
    T = J @ R
    S2 = T @ Sigma @ T.transpose(1, 2)
    A, B, C = S2[:, 0, 0] + DILATION, S2[:, 0, 1], S2[:, 1, 1] + DILATION
    det = A * C - B * B
    dets = torch.where(det > 0, det, torch.ones_like(det))
    conic = torch.stack([C / dets, -B / dets, A / dets], 1)
    mean2d = torch.stack([cam.fx * x / zs + cam.cx, cam.fy * y / zs + cam.cy], 1)
    with torch.no_grad():
        mid = 0.5 * (A + C)
        lam = mid + torch.sqrt(torch.clamp(mid * mid - det, min=0.1))
        r = torch.ceil(3.0 * torch.sqrt(lam))
        tx, ty = math.ceil(cam.width / TILE), math.ceil(cam.height / TILE)
        mx, my = mean2d[:, 0], mean2d[:, 1]
        # C's int() truncates toward zero
        x0 = torch.trunc((mx - r) / TILE).clamp(0, tx)
        x1 = torch.trunc((mx + r + TILE - 1) / TILE).clamp(0, tx)
        y0 = torch.trunc((my - r) / TILE).clamp(0, ty)
        y1 = torch.trunc((my + r + TILE - 1) / TILE).clamp(0, ty)
        keep = (z > NEAR_Z) & (det > 0) & (x1 > x0) & (y1 > y0)
        rect = torch.stack([x0, x1, y0, y1], 1)
    return mean2d, conic, z, keep, rect


def render(p: dict, cam: PinholeCamera, background=(0.0, 0.0, 0.0)) -> torch.Tensor:
    """[H, W, 3] image of the Gaussians ``p`` (means, log_scales, quats, opacity_logits, colours)."""
    mean2d, conic, depth, keep, rect = project(p, cam)
    dt = mean2d.dtype
    idx = torch.nonzero(keep).flatten()
    idx = idx[torch.sort(depth[idx].detach(), stable=True).indices]  # nearest first, ties by index
    m, q, rc = mean2d[idx], conic[idx], rect[idx]
    op = torch.sigmoid(p["opacity_logits"][idx])
    col = p["colours"][idx]
    H, W = cam.height, cam.width
    py, px = torch.meshgrid(torch.arange(H, dtype=dt), torch.arange(W, dtype=dt), indexing="ij")
    px, py = px.reshape(-1, 1), py.reshape(-1, 1)
    dx, dy = m[None, :, 0] - px, m[None, :, 1] - py
    power = -0.5 * (q[None, :, 0] * dx * dx + q[None, :, 2] * dy * dy) - q[None, :, 1] * dx * dy
    G = torch.exp(torch.where(power > 0, torch.zeros_like(power), power))
    alpha = torch.clamp(op[None, :] * G, max=ALPHA_MAX)
    with torch.no_grad():
        tpx, tpy = torch.div(px, TILE, rounding_mode="floor"), torch.div(py, TILE, rounding_mode="floor")
        in_rect = (tpx >= rc[None, :, 0]) & (tpx < rc[None, :, 1]) & (tpy >= rc[None, :, 2]) & (tpy < rc[None, :, 3])
        use = in_rect & (power <= 0) & (alpha >= ALPHA_MIN)
    alpha = torch.where(use, alpha, torch.zeros_like(alpha))
    with torch.no_grad():
        T_after = torch.cumprod(1 - alpha, dim=1)
        included = torch.cumsum((T_after < T_MIN).to(torch.int32), dim=1) == 0
    alpha = torch.where(included, alpha, torch.zeros_like(alpha))
    one = torch.ones_like(alpha[:, :1])
    T_before = torch.cumprod(torch.cat([one, 1 - alpha[:, :-1]], 1), dim=1)
    weights = alpha * T_before
    T_final = T_before[:, -1:] * (1 - alpha[:, -1:]) if alpha.shape[1] else one
    img = weights @ col + T_final * torch.as_tensor(background, dtype=dt)[None, :]
    return img.reshape(H, W, 3)
