"""Reference decoding of the detector's raw output in numpy: the twin of the C++ decoder
(runtime_cpp/src/perception/detector.cpp), used for evaluation during training and for the
parity tests. Rows are ``l, t, r, b`` (input px), centre-ness logit, class logits."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

STRIDES = (8, 16, 32)


@dataclass(frozen=True)
class DecodeParams:
    score_threshold: float = 0.05
    iou_threshold: float = 0.6
    pre_nms_top_k: int = 1000
    max_detections: int = 100


def grid_points(input_h: int, input_w: int, strides=STRIDES) -> np.ndarray:
    """[N, 2] point centres (x, y) in input pixels, level by level, row-major."""
    out = []
    for s in strides:
        ys, xs = np.meshgrid(np.arange(input_h // s), np.arange(input_w // s), indexing="ij")
        out.append(np.stack([xs.ravel(), ys.ravel()], 1) * s + s / 2)
    return np.concatenate(out).astype(np.float32)


def sigmoid(x: np.ndarray) -> np.ndarray:
    return 1.0 / (1.0 + np.exp(-x))


def nms(boxes: np.ndarray, scores: np.ndarray, iou_threshold: float) -> np.ndarray:
    """Greedy NMS; indices kept, highest score first (ties: lower index first)."""
    order = np.argsort(-scores, kind="stable")
    keep = []
    areas = (boxes[:, 2] - boxes[:, 0]) * (boxes[:, 3] - boxes[:, 1])
    while order.size:
        i = order[0]
        keep.append(i)
        rest = order[1:]
        ix0 = np.maximum(boxes[i, 0], boxes[rest, 0])
        iy0 = np.maximum(boxes[i, 1], boxes[rest, 1])
        ix1 = np.minimum(boxes[i, 2], boxes[rest, 2])
        iy1 = np.minimum(boxes[i, 3], boxes[rest, 3])
        inter = np.clip(ix1 - ix0, 0, None) * np.clip(iy1 - iy0, 0, None)
        iou = inter / (areas[i] + areas[rest] - inter + 1e-9)
        order = rest[iou <= iou_threshold]
    return np.array(keep, np.int64)


def decode(
    raw: np.ndarray, points: np.ndarray, scale: float, image_w: int, image_h: int, params: DecodeParams = DecodeParams()
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One image's raw output [N, 5 + C] -> (boxes [K, 4] xyxy original px, scores [K], classes [K]).

    score = sqrt(sigmoid(class) * sigmoid(centre-ness)); candidates above the threshold, the
    ``pre_nms_top_k`` best, class-wise NMS, the ``max_detections`` best overall; boxes are
    mapped back through the letterbox scale and clipped to the image.
    """
    num_classes = raw.shape[1] - 5
    ctr = sigmoid(raw[:, 4].astype(np.float64))
    scores = np.sqrt(sigmoid(raw[:, 5:].astype(np.float64)) * ctr[:, None])  # [N, C]
    rows, cls = np.nonzero(scores > params.score_threshold)
    sc = scores[rows, cls]
    if sc.size > params.pre_nms_top_k:
        top = np.argsort(-sc, kind="stable")[: params.pre_nms_top_k]
        rows, cls, sc = rows[top], cls[top], sc[top]
    d = raw[rows, :4].astype(np.float64)
    p = points[rows].astype(np.float64)
    boxes = np.concatenate([p - d[:, :2], p + d[:, 2:]], 1) / scale
    boxes[:, [0, 2]] = boxes[:, [0, 2]].clip(0, image_w)
    boxes[:, [1, 3]] = boxes[:, [1, 3]].clip(0, image_h)
    keep_all = []
    for c in range(num_classes):
        idx = np.nonzero(cls == c)[0]
        if idx.size:
            keep_all.append(idx[nms(boxes[idx], sc[idx], params.iou_threshold)])
    if not keep_all:
        return np.zeros((0, 4)), np.zeros(0), np.zeros(0, np.int64)
    keep = np.concatenate(keep_all)
    keep = keep[np.argsort(-sc[keep], kind="stable")][: params.max_detections]
    return boxes[keep], sc[keep], cls[keep].astype(np.int64)
