"""UODD (COCO) reader with a decoded, letterboxed image cache and geometric sampling.

Images are decoded once and letterboxed to the model's input size (aspect kept, grey pad at
the bottom/right), then kept in a ``.npy`` cache outside the repository, so an epoch costs no
JPEG decoding. Boxes are kept in the same letterboxed pixel frame (x0, y0, x1, y1).
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from hybrid_vio.errors import InputError

PAD_VALUE = 114  # grey of the letterbox border (same value in the C++ pre-processing)


def letterbox_scale(w: int, h: int, input_w: int, input_h: int) -> float:
    """Scale that fits a w x h image into the input (top-left anchored, aspect kept)."""
    return min(input_w / w, input_h / h)


def letterbox(image_bgr: np.ndarray, input_w: int, input_h: int) -> tuple[np.ndarray, float]:
    """RGB uint8 [input_h, input_w, 3] and the scale applied (the C++ twin: detector.cpp)."""
    h, w = image_bgr.shape[:2]
    s = letterbox_scale(w, h, input_w, input_h)
    nw, nh = max(1, int(round(w * s))), max(1, int(round(h * s)))
    resized = cv2.resize(image_bgr, (nw, nh), interpolation=cv2.INTER_AREA if s < 1 else cv2.INTER_LINEAR)
    out = np.full((input_h, input_w, 3), PAD_VALUE, np.uint8)
    out[:nh, :nw] = resized[:, :, ::-1]
    return out, s


@dataclass
class CocoSplit:
    images: list[dict]  # COCO image entries, in file order
    boxes: list[np.ndarray]  # per image [K, 4] xyxy in original pixels
    labels: list[np.ndarray]  # per image [K] class ids
    category_ids: list[int]  # COCO category id of class index i


def read_coco(annotations: str | Path, class_names: list[str], max_images: int = 0) -> CocoSplit:
    """Reads a COCO file; class index i is the category named ``class_names[i]``."""
    annotations = Path(annotations)
    try:
        coco = json.loads(annotations.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise InputError(f"{annotations}: not a readable COCO json ({exc})") from None
    for key in ("images", "annotations", "categories"):
        if key not in coco:
            raise InputError(f"{annotations}: COCO key '{key}' is missing")
    by_name = {c["name"]: c["id"] for c in coco["categories"]}
    missing = [n for n in class_names if n not in by_name]
    if missing:
        raise InputError(f"{annotations}: categories {missing} not found (file has {sorted(by_name)})")
    cat_to_cls = {by_name[n]: i for i, n in enumerate(class_names)}
    images = sorted(coco["images"], key=lambda im: im["file_name"])
    if max_images:
        images = images[:max_images]
    per_image: dict[int, list] = {im["id"]: [] for im in images}
    for a in coco["annotations"]:
        if a["image_id"] in per_image and a["category_id"] in cat_to_cls and not a.get("iscrowd", 0):
            x, y, w, h = a["bbox"]
            if w > 0 and h > 0:
                per_image[a["image_id"]].append((x, y, x + w, y + h, cat_to_cls[a["category_id"]]))
    boxes, labels = [], []
    for im in images:
        arr = np.array(per_image[im["id"]], np.float32).reshape(-1, 5)
        boxes.append(arr[:, :4].copy())
        labels.append(arr[:, 4].astype(np.int64))
    return CocoSplit(images, boxes, labels, [by_name[n] for n in class_names])


class LetterboxCache:
    """All images of a split, letterboxed to the input size, as one uint8 array [N, H, W, 3]."""

    def __init__(self, split: CocoSplit, image_dir: str | Path, input_w: int, input_h: int, cache_dir: str | Path, progress=None) -> None:
        image_dir = Path(image_dir)
        names = "|".join(im["file_name"] for im in split.images)
        key = hashlib.sha1((names + f"|{image_dir.resolve()}|{input_w}x{input_h}").encode()).hexdigest()[:16]
        cache_dir = Path(os.path.expanduser(str(cache_dir)))
        cache_dir.mkdir(parents=True, exist_ok=True)
        path = cache_dir / f"{key}.npy"
        scale_path = cache_dir / f"{key}.scales.npy"
        if path.exists() and scale_path.exists():
            self.images = np.load(path, mmap_mode="r")
            self.scales = np.load(scale_path)
        else:
            images = np.empty((len(split.images), input_h, input_w, 3), np.uint8)
            scales = np.empty(len(split.images), np.float64)
            iterator = range(len(split.images))
            for i in progress(iterator, desc="caching images") if progress else iterator:
                file = image_dir / split.images[i]["file_name"]
                bgr = cv2.imread(str(file), cv2.IMREAD_COLOR)
                if bgr is None:
                    raise InputError(f"{file}: image not readable")
                images[i], scales[i] = letterbox(bgr, input_w, input_h)
            for arr, dst in ((images, path), (scales, scale_path)):
                tmp = dst.with_suffix(".tmp.npy")
                np.save(tmp, arr)
                os.replace(tmp, dst)
            self.images, self.scales = images, scales
        self.boxes = [b * s for b, s in zip(split.boxes, self.scales)]  # letterboxed pixels
        self.labels = split.labels

    def __len__(self) -> int:
        return len(self.images)


def jitter_sample(
    image: np.ndarray, boxes: np.ndarray, labels: np.ndarray, rng: np.random.Generator, aug, min_side_px: float = 3.0
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Random scale + placement + flips of one letterboxed sample (input size kept)."""
    h, w = image.shape[:2]
    s = float(rng.uniform(aug.scale_min, aug.scale_max))
    nw, nh = max(8, int(round(w * s))), max(8, int(round(h * s)))
    resized = cv2.resize(np.ascontiguousarray(image), (nw, nh), interpolation=cv2.INTER_LINEAR)
    # place the resized image so that the canvas shows a random window of it (or holds it whole)
    dx = int(rng.integers(min(0, w - nw), max(0, w - nw) + 1))
    dy = int(rng.integers(min(0, h - nh), max(0, h - nh) + 1))
    out = np.full_like(image, PAD_VALUE)
    x0, y0 = max(dx, 0), max(dy, 0)
    x1, y1 = min(dx + nw, w), min(dy + nh, h)
    out[y0:y1, x0:x1] = resized[y0 - dy : y1 - dy, x0 - dx : x1 - dx]
    b = boxes * (nw / w) if len(boxes) else boxes.copy()
    if len(b):
        b = b.copy()
        b[:, [1, 3]] = boxes[:, [1, 3]] * (nh / h)
        b[:, [0, 2]] += dx
        b[:, [1, 3]] += dy
        area0 = (b[:, 2] - b[:, 0]) * (b[:, 3] - b[:, 1])
        b[:, [0, 2]] = b[:, [0, 2]].clip(0, w)
        b[:, [1, 3]] = b[:, [1, 3]].clip(0, h)
        area1 = (b[:, 2] - b[:, 0]) * (b[:, 3] - b[:, 1])
        keep = (area1 > 0.4 * area0) & ((b[:, 2] - b[:, 0]) >= min_side_px) & ((b[:, 3] - b[:, 1]) >= min_side_px)
        b, labels = b[keep], labels[keep]
    if rng.random() < aug.hflip:
        out = out[:, ::-1]
        if len(b):
            b = np.stack([w - b[:, 2], b[:, 1], w - b[:, 0], b[:, 3]], 1)
    if rng.random() < aug.vflip:
        out = out[::-1]
        if len(b):
            b = np.stack([b[:, 0], h - b[:, 3], b[:, 2], h - b[:, 1]], 1)
    return np.ascontiguousarray(out), b.astype(np.float32).reshape(-1, 4), labels


def mosaic_sample(cache: LetterboxCache, idx: list[int], rng: np.random.Generator, aug):
    """2x2 mosaic of four half-size samples (more objects and contexts per image)."""
    h, w = cache.images.shape[1:3]
    out = np.full((h, w, 3), PAD_VALUE, np.uint8)
    all_b, all_l = [], []
    for k, i in enumerate(idx):
        img, b, l = jitter_sample(cache.images[i], cache.boxes[i], cache.labels[i], rng, aug)
        small = cv2.resize(img, (w // 2, h // 2), interpolation=cv2.INTER_AREA)
        ox, oy = (k % 2) * (w // 2), (k // 2) * (h // 2)
        out[oy : oy + h // 2, ox : ox + w // 2] = small
        if len(b):
            b = b * 0.5 + np.array([ox, oy, ox, oy], np.float32)
            keep = ((b[:, 2] - b[:, 0]) >= 3) & ((b[:, 3] - b[:, 1]) >= 3)
            all_b.append(b[keep])
            all_l.append(l[keep])
    b = np.concatenate(all_b) if all_b else np.zeros((0, 4), np.float32)
    l = np.concatenate(all_l) if all_l else np.zeros((0,), np.int64)
    return out, b, l


def coco_sets_under(folder: Path) -> list[Path]:
    """The COCO sets (folders with annotations.json) at or directly below ``folder``."""
    if (folder / "annotations.json").is_file():
        return [folder]
    sets = sorted(p.parent for p in folder.glob("*/annotations.json"))
    if not sets:
        raise InputError(f"data.extra_train: {folder} holds no annotations.json (nor do its sub-folders)")
    return sets


class _Rows:
    """Row access across several image arrays, as one [N, H, W, 3] array would give it."""

    def __init__(self, arrays: list, index: list[tuple[int, int]]) -> None:
        self.arrays, self.index = arrays, index
        self.shape = (len(index), *arrays[0].shape[1:])

    def __getitem__(self, i):
        a, j = self.index[int(i)]
        return self.arrays[a][j]

    def __len__(self) -> int:
        return len(self.index)


class TrainPool:
    """Several letterbox caches as one training set; each cache's images repeated ``repeat``
    times per epoch (renders oversampled beside UODD train)."""

    def __init__(self, caches: list[LetterboxCache], repeats: list[int]) -> None:
        index = [(a, j) for a, (c, r) in enumerate(zip(caches, repeats)) for _ in range(r) for j in range(len(c))]
        self.images = _Rows([c.images for c in caches], index)
        self.boxes = [caches[a].boxes[j] for a, j in index]
        self.labels = [caches[a].labels[j] for a, j in index]

    def __len__(self) -> int:
        return len(self.images)
