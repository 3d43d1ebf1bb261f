"""Fitting every channel of a set of frames, the medium's JSON, and the restored images (M8)
with the colour statistics that judge them."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np

from hybrid_vio.errors import InputError
from hybrid_vio.io.atomic import write_bytes_atomic, write_text_atomic
from hybrid_vio.medium.fit import fit_pixels
from hybrid_vio.medium.model import MODELS, ChannelFit, restore
from hybrid_vio.medium.samples import Frames, truth_of


def fit_frames(frames: Frames, model: str) -> list[ChannelFit]:
    C = frames.lin.shape[-1]
    return [fit_pixels(model, frames.lin[..., c], frames.dist_m) for c in range(C)]


def medium_doc(frames: Frames, fits: list[ChannelFit]) -> dict:
    doc = {
        "model": fits[0].model,
        "source": frames.source,
        "frames": frames.names,
        "info": frames.info,
        "channels": ["R", "G", "B"] if len(fits) == 3 else ["Y"],
        "fits": [{"params": f.params, "sigma": f.sigma, "rms": f.rms, "n": f.n} for f in fits],
        "beta_per_m": [f.beta_per_m for f in fits],
        "B": [f.B for f in fits],
        "beta_B_per_m": [f.beta_B_per_m for f in fits],
    }
    truth = truth_of(frames)
    if truth is not None:  # evaluation against the simulated water
        doc["truth"] = truth
        doc["rel_error"] = {k: [abs(a / b - 1) for a, b in zip(doc[k], truth[k])] for k in ("beta_per_m", "B")}
    return doc


def load_medium(path: str | Path) -> list[ChannelFit]:
    path = Path(path)
    try:
        doc = json.loads(path.read_text())
        fits = [ChannelFit(doc["model"], f["params"], f["sigma"], f["rms"], f["n"]) for f in doc["fits"]]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise InputError(f"{path}: not a medium.json of `hvio medium fit` ({exc})") from None
    if fits[0].model not in MODELS:
        raise InputError(f"{path}: field 'model' = {fits[0].model!r} is not one of {MODELS}")
    return fits


def grey_world(img: np.ndarray, valid: np.ndarray) -> float:
    """Grey-world imbalance: the largest relative deviation of a channel's mean from the mean
    of the channels (0 = neutral)."""
    m = np.array([img[..., c][valid].mean() for c in range(img.shape[-1])])
    return float(np.abs(m / m.mean() - 1).max())


def depth_correlation(img: np.ndarray, dist: np.ndarray, valid: np.ndarray) -> float:
    """Pearson correlation of luminance with distance over valid pixels (the veil makes far
    pixels brighter or bluer; a restored image should depend less on distance)."""
    y = img[valid].mean(axis=-1)
    return float(np.corrcoef(y, dist[valid])[0, 1])


def to_png8(lin: np.ndarray, valid: np.ndarray, gamma: float = 2.2, white: float | None = None) -> np.ndarray:
    """Linear [H, W, C] -> 8-bit BGR/grey for viewing: scaled so the 99th percentile of the valid
    pixels is white (``white`` fixes the scale), gamma-encoded; invalid pixels black."""
    x = np.nan_to_num(lin, nan=0.0)
    w = white if white is not None else float(np.percentile(x[valid], 99)) or 1.0
    out = (np.clip(x / w, 0, 1) ** (1 / gamma) * 255 + 0.5).astype(np.uint8)
    out[~valid] = 0
    return out[..., ::-1] if out.shape[-1] == 3 else out[..., 0]


def write_restored(frames: Frames, fits: list[ChannelFit], out_dir: Path) -> list[dict]:
    """Per frame: input and restored PNGs side by side, and their colour statistics."""
    out_dir.mkdir(parents=True, exist_ok=True)
    rows = []
    for k, name in enumerate(frames.names):
        lin, d = frames.lin[k], frames.dist_m[k]
        J = restore(lin, d, fits)
        valid = np.isfinite(d) & np.all(np.isfinite(J), axis=-1)
        if valid.sum() < 100:
            raise InputError(f"frame {name}: fewer than 100 pixels with a distance")
        row = {
            "frame": name,
            "valid_fraction": float(valid.mean()),
            "restored_finite_in_range": float(np.mean((J[valid] >= -0.05) & (J[valid] <= 4.0))),
        }
        if lin.shape[-1] == 3:
            row.update(grey_world_input=grey_world(lin, valid), grey_world_restored=grey_world(J, valid))
        row.update(depth_corr_input=depth_correlation(lin, d, valid), depth_corr_restored=depth_correlation(J, d, valid))
        pair = np.concatenate([to_png8(lin, valid), to_png8(J, valid)], axis=1)
        ok, buf = cv2.imencode(".png", pair)
        write_bytes_atomic(out_dir / f"{name}_input_restored.png", buf.tobytes())
        rows.append(row)
    return rows


def write_doc(path: Path, doc: dict) -> None:
    write_text_atomic(path, json.dumps(doc, indent=1) + "\n")
