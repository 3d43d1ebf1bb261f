"""Animals that look like the real ones: each wears a real UODD training instance of its class.

Per animal (seeded by the scene seed and the animal's id) one box of its class is picked from
``uodd/annotations/instances_train.json``; the box is cut from its image with its silhouette
(segmented by GrabCut from the box's ellipse, smoothed), turned so the silhouette's long axis
runs along the animal's x, cropped to the silhouette and resampled to an N x N map over the
animal's top view (u along x, v along y, both in [-1, 1], the animal's species size). The map
holds

* albedo (linear RGB): the crop over the colour of the seabed around it in its image, both
  less the real water's veil (estimated from the image's darkest pixels), half of the real
  water's cast kept (CAST_KEPT), times the simulated floor's mean albedo, so the animal
  stands out from the simulated floor as much as it did from the real one;
* relief h in [0, 1] (0 off the silhouette): a dome from the distance to the silhouette's
  edge plus the crop's fine luminance (ribs, papillae, spines), and its slopes.

The ray caster (sim_cpp/src/raycast.cpp) intersects that height field, so one instance is a
3-D object seen consistently from every viewpoint, and the water, lamps and backscatter act
on it as on everything else. Starfish (not in UODD) and scenes without the data keep the
procedural texture; the segmentation of each instance is cached in
``~/.cache/hybrid_vio/sim_appearance`` (``HVIO_CACHE`` moves it). The images are read from
``../shared/data/uodd`` beside the repository (``HVIO_SHARED_DATA`` overrides the data
folder) at render time, never copied into the repository.
"""

from __future__ import annotations

import functools
import json
import os
import sys
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from hybrid_vio.errors import InputError

MAP_N = 64  # texels across an animal's top view
# the short side of a box worn, per species: smaller boxes carry too little texture and are
# blurred more often (UODD median short sides: cucumber 45, urchin 30, scallop 60 px)
MIN_BOX_PX = {"sea_cucumber": 40, "sea_urchin": 40, "scallop": 40}
CACHE_VERSION = 9
UODD_CLASS = {"sea_cucumber": 0, "sea_urchin": 1, "scallop": 2}
# dome profile exponent (flatter shells have a smaller one) and the weight of the fine relief
_RELIEF = {"sea_cucumber": (0.5, 0.30), "sea_urchin": (0.6, 0.35), "scallop": (0.3, 0.25)}
# how much of the real water's colour cast the crops keep (0: divided out per channel, the
# reflectance alone; 1: all of it). The detector learnt the species in that water's colour: see
# docs/simulator.md for the measured effect of this choice
CAST_KEPT = 0.5
_REPO_ROOT = Path(__file__).resolve().parents[2]


def uodd_root() -> Path:
    """Where the UODD data is looked for: $HVIO_SHARED_DATA/uodd, else ../shared/data/uodd."""
    base = os.environ.get("HVIO_SHARED_DATA")
    return (Path(base) if base else _REPO_ROOT.parent / "shared" / "data") / "uodd"


def _cache_dir() -> Path:
    base = os.environ.get("HVIO_CACHE") or Path.home() / ".cache" / "hybrid_vio"
    return Path(base) / "sim_appearance" / f"v{CACHE_VERSION}_n{MAP_N}"


@dataclass(frozen=True)
class UoddInstance:
    cls: str
    ann_id: int
    file_name: str
    bbox_xywh: tuple[float, float, float, float]


@functools.lru_cache(maxsize=4)
def train_instances(root: Path) -> dict[str, list[UoddInstance]]:
    """Per species, the training boxes whole enough to wear: at least MIN_BOX_PX[species] on
    the short side and not cut by the image border."""
    path = root / "annotations" / "instances_train.json"
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
        images = {im["id"]: im for im in doc["images"]}
        anns = doc["annotations"]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise InputError(f"{path}: not a readable COCO annotation file ({exc})") from None
    out: dict[str, list[UoddInstance]] = {c: [] for c in UODD_CLASS}
    by_id = {i: c for c, i in UODD_CLASS.items()}
    for a in anns:
        cls = by_id.get(a.get("category_id"))
        im = images.get(a.get("image_id"))
        if cls is None or im is None:
            continue
        x, y, w, h = (float(v) for v in a["bbox"])
        if min(w, h) < MIN_BOX_PX[cls] or x < 2 or y < 2 or x + w > im["width"] - 2 or y + h > im["height"] - 2:
            continue
        out[cls].append(UoddInstance(cls, int(a["id"]), im["file_name"], (x, y, w, h)))
    return out


def _srgb_to_linear(x: np.ndarray) -> np.ndarray:
    return np.where(x <= 0.04045, x / 12.92, ((x + 0.055) / 1.055) ** 2.4)


def _foreground(crop_bgr: np.ndarray, rect: tuple[int, int, int, int]) -> np.ndarray:
    """uint8 {0, 1} mask of the object in the box ``rect`` (x, y, w, h) of the crop: GrabCut,
    then its largest connected part; an ellipse in the box where GrabCut finds too little."""
    x, y, w, h = rect
    # prior: the ellipse inscribed in the box probably the animal, the rest of the box probably
    # seabed, outside the box seabed (GrabCut from the rectangle alone keeps most of the box)
    mask = np.full(crop_bgr.shape[:2], cv2.GC_BGD, np.uint8)
    mask[y : y + h, x : x + w] = cv2.GC_PR_BGD
    cv2.ellipse(mask, (x + w // 2, y + h // 2), (max(w // 2, 1), max(h // 2, 1)), 0, 0, 360, cv2.GC_PR_FGD, -1)
    cv2.ellipse(mask, (x + w // 2, y + h // 2), (max(w // 5, 1), max(h // 5, 1)), 0, 0, 360, cv2.GC_FGD, -1)
    bgd, fgd = np.zeros((1, 65), np.float64), np.zeros((1, 65), np.float64)
    cv2.setRNGSeed(0)  # GrabCut's GMM initialisation: the same mask on every machine
    cv2.grabCut(crop_bgr, mask, None, bgd, fgd, 5, cv2.GC_INIT_WITH_MASK)
    fg = ((mask == cv2.GC_FGD) | (mask == cv2.GC_PR_FGD)).astype(np.uint8)
    # within the box's ellipse (a little larger), closed and smoothed: an animal's outline, not
    # GrabCut's ragged edge along the weed and shadows of the seabed
    prior = np.zeros_like(fg)
    cv2.ellipse(prior, (x + w // 2, y + h // 2), (int(0.6 * w) + 1, int(0.6 * h) + 1), 0, 0, 360, 1, -1)
    k = max(3, int(0.12 * min(w, h)) | 1)
    fg = cv2.morphologyEx(fg & prior, cv2.MORPH_CLOSE, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k, k)))
    fg = (cv2.GaussianBlur(fg.astype(np.float32), (0, 0), k / 3) > 0.5).astype(np.uint8)
    n, lab, stats, _ = cv2.connectedComponentsWithStats(fg)
    if n > 1:
        fg = (lab == 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))).astype(np.uint8)
        contours, _ = cv2.findContours(fg, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        fg = cv2.drawContours(np.zeros_like(fg), contours, -1, 1, -1)  # holes filled
    if fg.sum() < 0.25 * w * h:
        fg = np.zeros_like(fg)
        cv2.ellipse(fg, (x + w // 2, y + h // 2), (max(w // 2 - 1, 1), max(h // 2 - 1, 1)), 0, 0, 360, 1, -1)
    return fg


def _upright(crop: np.ndarray, fg: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Turn crop and mask so the silhouette's long axis is horizontal; cut to the silhouette."""
    ys, xs = np.nonzero(fg)
    pts = np.stack([xs, ys], 1).astype(np.float64)
    mean = pts.mean(0)
    evals, evecs = np.linalg.eigh(np.cov((pts - mean).T))
    major = evecs[:, int(np.argmax(evals))]
    angle = float(np.degrees(np.arctan2(major[1], major[0])))
    h, w = fg.shape
    diag = int(np.ceil(np.hypot(h, w)))
    M = cv2.getRotationMatrix2D((float(mean[0]), float(mean[1])), angle, 1.0)
    M[:, 2] += [diag / 2 - mean[0], diag / 2 - mean[1]]
    crop_r = cv2.warpAffine(crop, M, (diag, diag), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT)
    fg_r = cv2.warpAffine(fg, M, (diag, diag), flags=cv2.INTER_NEAREST)
    ys, xs = np.nonzero(fg_r)
    y0, y1, x0, x1 = ys.min(), ys.max() + 1, xs.min(), xs.max() + 1
    return crop_r[y0:y1, x0:x1], fg_r[y0:y1, x0:x1]


def segment_instance(root: Path, inst: UoddInstance) -> dict[str, np.ndarray]:
    """The instance's upright crop resampled to MAP_N x MAP_N: ``ratio`` [N, N, 3] linear RGB
    over the seabed around it (RGB order), ``mask`` [N, N] uint8; cached on disk."""
    cache = _cache_dir() / f"{inst.ann_id}.npz"
    if cache.is_file():
        with np.load(cache) as z:
            return {k: z[k] for k in ("signal", "seabed", "mask")}
    path = root / "train" / inst.file_name
    img = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if img is None:
        raise InputError(f"{path}: not a readable image (UODD annotation {inst.ann_id})")
    x, y, w, h = inst.bbox_xywh
    m = 0.2 * max(w, h)  # GrabCut needs some background around the box
    X0, Y0 = int(max(0, x - m)), int(max(0, y - m))
    X1, Y1 = int(min(img.shape[1], x + w + m)), int(min(img.shape[0], y + h + m))
    crop = img[Y0:Y1, X0:X1]
    s = min(1.0, 160.0 / max(crop.shape[:2]))  # segment at <= 160 px: fast, enough for a 64 map
    small = cv2.resize(crop, None, fx=s, fy=s, interpolation=cv2.INTER_AREA) if s < 1 else crop
    rect = (int((x - X0) * s), int((y - Y0) * s), max(int(w * s), 2), max(int(h * s), 2))
    # (tried: the box's ellipse for urchins and scallops instead of GrabCut, which takes some
    # of their shadows in: the detector found them less often, docs/simulator.md)
    fg = _foreground(small, rect)
    up, fg_up = _upright(small, fg)
    tex = cv2.resize(up, (MAP_N, MAP_N), interpolation=cv2.INTER_AREA)
    mask = cv2.resize(fg_up, (MAP_N, MAP_N), interpolation=cv2.INTER_NEAREST)
    lin = _srgb_to_linear(tex[..., ::-1].astype(np.float64) / 255.0)
    # the seabed around the animal (the crop off the silhouette), not the whole image: a frame
    # full of urchins would make them as bright as the floor
    around = np.median(_srgb_to_linear(small[fg == 0][:, ::-1].astype(np.float64) / 255.0), 0)
    # the real water's veil added to animal and seabed alike flattens their ratio: take it out
    # first, estimated as the image's darkest colour (a dark-pixel prior, as Sea-thru does)
    whole = _srgb_to_linear(cv2.resize(img, (160, 120), interpolation=cv2.INTER_AREA)[..., ::-1] / 255.0)
    veil = 0.9 * np.percentile(whole.reshape(-1, 3), 1.0, axis=0)
    signal = np.maximum(lin - veil, 0.0).astype(np.float32)
    seabed = np.maximum(around - veil, 1e-3).astype(np.float32)
    cache.parent.mkdir(parents=True, exist_ok=True)
    tmp = cache.with_name(f"{cache.stem}.{os.getpid()}.tmp.npz")
    np.savez_compressed(tmp, signal=signal, seabed=seabed, mask=mask)
    os.replace(tmp, cache)  # atomic: worker processes may segment the same instance
    return {"signal": signal, "seabed": seabed, "mask": mask}


def albedo_ratio(seg: dict[str, np.ndarray], cast_kept: float = CAST_KEPT) -> np.ndarray:
    """[N, N, 3] the instance's reflectance relative to the seabed around it: the veil-free
    signal over the seabed's, per channel (cast_kept 0) or over its mean (1: the real water's
    colour stays in the animal); in between, the geometric blend."""
    seabed = seg["seabed"].astype(np.float64)
    ref = seabed ** (1.0 - cast_kept) * float(seabed.mean()) ** cast_kept
    return np.clip(seg["signal"] / ref, 0.0, 4.0)


def appearance_map(seg: dict[str, np.ndarray], cls: str, floor_albedo_rgb: np.ndarray) -> np.ndarray:
    """[N, N, 6] float32 for the kernel: albedo rgb, relief h, dh/du, dh/dv (u, v span 2)."""
    mask = seg["mask"].astype(np.uint8)
    inside = mask > 0
    ratio = albedo_ratio(seg)
    albedo = np.clip(ratio * floor_albedo_rgb, 0.0, 0.95).astype(np.float32)
    # off the silhouette the albedo is the nearest inside colour: no background bleeds in bilinearly
    albedo = cv2.inpaint((albedo * 255).astype(np.uint8), (~inside).astype(np.uint8), 3, cv2.INPAINT_TELEA)
    albedo = np.where(inside[..., None], np.clip(ratio * floor_albedo_rgb, 0, 0.95), albedo / 255.0)
    power, detail = _RELIEF[cls]
    dist = cv2.distanceTransform(np.pad(mask, 1), cv2.DIST_L2, 5)[1:-1, 1:-1]
    dome = (dist / max(float(dist.max()), 1e-6)) ** power
    lum = albedo.mean(-1)
    fine = lum - cv2.GaussianBlur(lum, (0, 0), 2.0)
    fine = fine / max(float(np.abs(fine[inside]).max()) if inside.any() else 1.0, 1e-6)
    h = np.where(inside, np.clip(0.1 + 0.9 * dome + detail * fine * dome, 0.08, 1.0), 0.0)
    h = cv2.GaussianBlur(h.astype(np.float32), (3, 3), 0.7) * inside  # smooth slopes, sharp silhouette
    h = np.where(inside, np.maximum(h, 0.08), 0.0).astype(np.float32)
    dh_dv, dh_du = np.gradient(h, 2.0 / MAP_N)
    return np.concatenate([albedo.astype(np.float32), h[..., None], dh_du[..., None], dh_dv[..., None]], -1).astype(np.float32)


_warned = False


def _data_present(root: Path) -> bool:
    global _warned
    if (root / "annotations" / "instances_train.json").is_file():
        return True
    if not _warned:
        print(f"[sim] UODD not found at {root} (set HVIO_SHARED_DATA): animals keep the procedural texture", file=sys.stderr)
        _warned = True
    return False


def pick_instances(animals, seed: int) -> list[UoddInstance | None]:
    """The UODD instance each animal wears (None: procedural), from (seed, animal id) alone."""
    root = uodd_root()
    if not _data_present(root):
        return [None] * len(animals)
    pool = train_instances(root)
    out: list[UoddInstance | None] = []
    for a in animals:
        cands = pool.get(a.cls, [])
        rng = np.random.default_rng([seed, 7331, a.id])
        out.append(cands[int(rng.integers(len(cands)))] if cands else None)
    return out


def animal_appearances(animals, seed: int, floor_albedo_rgb: np.ndarray) -> tuple[np.ndarray, np.ndarray, list]:
    """Maps for the animals of UODD species: (atlas [n, N, N, 6], index per animal (-1: the
    procedural texture), the UoddInstance each wears or None). Without the data, every animal
    keeps the procedural texture and one line on stderr says why."""
    worn = pick_instances(animals, seed)
    index = np.full(len(animals), -1, dtype=np.int32)
    maps = []
    for k, (a, inst) in enumerate(zip(animals, worn)):
        if inst is not None:
            maps.append(appearance_map(segment_instance(uodd_root(), inst), a.cls, floor_albedo_rgb))
            index[k] = len(maps) - 1
    atlas = np.stack(maps) if maps else np.zeros((0, MAP_N, MAP_N, 6), np.float32)
    return np.ascontiguousarray(atlas, dtype=np.float32), index, worn
