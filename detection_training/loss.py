"""FCOS-style target assignment and loss (focal classification, GIoU boxes, centre-ness BCE)."""

from __future__ import annotations

import torch
import torch.nn.functional as F


def assign(
    points: torch.Tensor,
    strides: torch.Tensor,
    level_lo: torch.Tensor,
    level_hi: torch.Tensor,
    boxes: torch.Tensor,
    labels: torch.Tensor,
    radius: float,
):
    """Per point: the class (-1 = background) and the box it regresses to ([N], [N, 4]).

    A point is positive for a box when it lies inside the box and within ``radius`` strides of
    the box centre, and the box's largest centre-to-side distance falls in the point's level
    range; among several such boxes the smallest wins.
    """
    n = points.shape[0]
    if boxes.numel() == 0:
        return torch.full((n,), -1, dtype=torch.long), torch.zeros(n, 4)
    px, py = points[:, 0:1], points[:, 1:2]
    l = px - boxes[None, :, 0]
    t = py - boxes[None, :, 1]
    r = boxes[None, :, 2] - px
    b = boxes[None, :, 3] - py
    ltrb = torch.stack([l, t, r, b], -1)  # [N, M, 4]
    inside = ltrb.min(-1).values > 0
    cx = (boxes[:, 0] + boxes[:, 2]) / 2
    cy = (boxes[:, 1] + boxes[:, 3]) / 2
    rad = strides[:, None] * radius
    near = ((px - cx[None]).abs() < rad) & ((py - cy[None]).abs() < rad)
    m = ltrb.max(-1).values
    in_level = (m >= level_lo[:, None]) & (m <= level_hi[:, None])
    ok = inside & near & in_level
    area = ((boxes[:, 2] - boxes[:, 0]) * (boxes[:, 3] - boxes[:, 1]))[None].expand(n, -1)
    area = torch.where(ok, area, torch.full_like(area, float("inf")))
    best_area, best = area.min(1)
    cls = torch.where(torch.isfinite(best_area), labels[best], torch.full_like(best, -1))
    return cls, boxes[best]


def giou_loss(pred: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """1 - GIoU of xyxy boxes, per row."""
    ix0 = torch.max(pred[:, 0], target[:, 0])
    iy0 = torch.max(pred[:, 1], target[:, 1])
    ix1 = torch.min(pred[:, 2], target[:, 2])
    iy1 = torch.min(pred[:, 3], target[:, 3])
    inter = (ix1 - ix0).clamp(min=0) * (iy1 - iy0).clamp(min=0)
    ap = (pred[:, 2] - pred[:, 0]) * (pred[:, 3] - pred[:, 1])
    at = (target[:, 2] - target[:, 0]) * (target[:, 3] - target[:, 1])
    union = ap + at - inter + 1e-6
    iou = inter / union
    ex0 = torch.min(pred[:, 0], target[:, 0])
    ey0 = torch.min(pred[:, 1], target[:, 1])
    ex1 = torch.max(pred[:, 2], target[:, 2])
    ey1 = torch.max(pred[:, 3], target[:, 3])
    enclose = (ex1 - ex0) * (ey1 - ey0) + 1e-6
    return 1 - (iou - (enclose - union) / enclose)


class DetectionLoss:
    def __init__(self, points: torch.Tensor, strides: torch.Tensor, level_ranges, num_classes: int, radius: float) -> None:
        self.points, self.strides, self.num_classes, self.radius = points, strides, num_classes, radius
        lvl = torch.log2(strides).long() - 3  # strides 8, 16, 32 -> 0, 1, 2
        r = torch.tensor(level_ranges, dtype=torch.float32)
        self.lo, self.hi = r[lvl], r[lvl + 1]

    def __call__(self, pred: torch.Tensor, boxes: list[torch.Tensor], labels: list[torch.Tensor]) -> dict:
        b = pred.shape[0]
        cls_t, box_t = zip(*[assign(self.points, self.strides, self.lo, self.hi, bx, lb, self.radius) for bx, lb in zip(boxes, labels)])
        cls_t = torch.stack(cls_t)  # [B, N]
        box_t = torch.stack(box_t)  # [B, N, 4]
        pos = cls_t >= 0
        num_pos = max(float(pos.sum()), 1.0)
        onehot = F.one_hot(cls_t.clamp(min=0), self.num_classes).float() * pos[..., None]
        cls_logits = pred[..., 5:]
        loss_cls = sigmoid_focal(cls_logits, onehot).sum() / num_pos
        if pos.any():
            pts = self.points[None].expand(b, -1, -1)[pos]
            dist = pred[..., :4][pos]
            pbox = torch.cat([pts - dist[:, :2], pts + dist[:, 2:]], 1)
            tbox = box_t[pos]
            lt = pts - tbox[:, :2]
            rb = tbox[:, 2:] - pts
            ctr_t = torch.sqrt(
                (torch.min(lt[:, 0], rb[:, 0]) / torch.max(lt[:, 0], rb[:, 0])).clamp(min=0)
                * (torch.min(lt[:, 1], rb[:, 1]) / torch.max(lt[:, 1], rb[:, 1])).clamp(min=0)
            )
            loss_box = (giou_loss(pbox, tbox) * ctr_t).sum() / ctr_t.sum().clamp(min=1e-6)
            loss_ctr = F.binary_cross_entropy_with_logits(pred[..., 4][pos], ctr_t, reduction="sum") / num_pos
        else:
            loss_box = pred.sum() * 0.0
            loss_ctr = pred.sum() * 0.0
        total = loss_cls + 2.0 * loss_box + loss_ctr
        return {"loss": total, "cls": loss_cls.detach(), "box": loss_box.detach(), "ctr": loss_ctr.detach(), "num_pos": num_pos / b}


def sigmoid_focal(logits: torch.Tensor, target: torch.Tensor, alpha: float = 0.25, gamma: float = 2.0) -> torch.Tensor:
    p = torch.sigmoid(logits)
    ce = F.binary_cross_entropy_with_logits(logits, target, reduction="none")
    p_t = p * target + (1 - p) * (1 - target)
    a_t = alpha * target + (1 - alpha) * (1 - target)
    return a_t * ce * (1 - p_t) ** gamma
