"""Training loop of the species detector: deterministic, resumable, logged, with curves.

Each epoch seeds numpy and torch with ``seed + epoch``, so a run resumed from the checkpoint
of epoch k draws the same batches and augmentations as an uninterrupted one. Checkpoints are
plain state_dicts (torch.save; read back with weights_only=True).
"""

from __future__ import annotations

import copy
import json
import math
import os
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch

from detection_training.augment import UnderwaterAugment
from detection_training.config import DetectorTrainConfig
from detection_training.data import LetterboxCache, TrainPool, coco_sets_under, jitter_sample, mosaic_sample, read_coco
from detection_training.decode import DecodeParams, decode, grid_points
from detection_training.loss import DetectionLoss
from detection_training.model import build_detector, count_parameters, points
from hybrid_vio.errors import InputError, ModelError

CHECKPOINT = "last.pt"
BEST = "best.pt"


def _resolve(root: str, config_dir: Path) -> Path:
    p = Path(os.path.expanduser(root))
    return p if p.is_absolute() else (config_dir / p).resolve()


class EMA:
    """Exponential moving average of the weights (evaluated and exported instead of the raw net)."""

    def __init__(self, model: torch.nn.Module, decay: float) -> None:
        self.model = copy.deepcopy(model).eval()
        for p in self.model.parameters():
            p.requires_grad_(False)
        self.decay = decay
        self.updates = 0

    @torch.no_grad()
    def update(self, model: torch.nn.Module) -> None:
        self.updates += 1
        d = self.decay * (1 - math.exp(-self.updates / 2000))  # ramp: early weights are forgotten fast
        msd = model.state_dict()
        for k, v in self.model.state_dict().items():
            if v.dtype.is_floating_point:
                v.mul_(d).add_(msd[k].detach(), alpha=1 - d)
            else:
                v.copy_(msd[k])


def to_input(batch_u8: np.ndarray) -> torch.Tensor:
    """uint8 [B, H, W, 3] RGB -> float [B, 3, H, W] in [0, 1]."""
    return torch.from_numpy(np.array(batch_u8, copy=True)).permute(0, 3, 1, 2).float().div_(255.0)


def normalise(x: torch.Tensor, mean, std) -> torch.Tensor:
    return (x - torch.tensor(mean).view(1, 3, 1, 1)) / torch.tensor(std).view(1, 3, 1, 1)


MEAN = (0.0, 0.0, 0.0)  # the contract's normalisation; inputs are scaled to [0, 1] first
STD = (1.0, 1.0, 1.0)


@torch.no_grad()
def evaluate(model: torch.nn.Module, cache: LetterboxCache, split, gt, batch: int = 32) -> dict:
    """COCO mAP of the torch model on a cached split (same decoding as the runtime)."""
    from hybrid_vio.eval.detection_metrics import DetectionRecord, coco_map

    model.eval()
    h, w = cache.images.shape[1:3]
    pts = grid_points(h, w)
    dets = []
    for i0 in range(0, len(cache), batch):
        raw = model(normalise(to_input(cache.images[i0 : i0 + batch]), MEAN, STD)).numpy()
        for j, r in enumerate(raw):
            im = split.images[i0 + j]
            boxes, scores, classes = decode(r, pts, float(cache.scales[i0 + j]), im["width"], im["height"], DecodeParams())
            dets += [DetectionRecord(im["id"], split.category_ids[c], float(s), tuple(b)) for b, s, c in zip(boxes, scores, classes)]
    return coco_map(gt, dets, [im["id"] for im in split.images])


def _save(obj, path: Path) -> None:
    tmp = path.with_suffix(".tmp")
    torch.save(obj, tmp)
    os.replace(tmp, path)


def plot_curves(log: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    ep = [r["epoch"] for r in log]
    for k in ("loss", "cls", "box", "ctr"):
        ax[0].plot(ep, [r[k] for r in log], label=k)
    ax[0].set_xlabel("epoch"), ax[0].set_ylabel("training loss (epoch mean)"), ax[0].legend(), ax[0].grid(alpha=0.3)
    ev = [r for r in log if "val" in r]
    if ev:
        ax[1].plot([r["epoch"] for r in ev], [r["val"]["map50"] for r in ev], "o-", label="mAP@0.5")
        ax[1].plot([r["epoch"] for r in ev], [r["val"]["map50_95"] for r in ev], "o-", label="mAP@0.5:0.95")
        for name in ev[-1]["val"]["per_class"]:
            ax[1].plot([r["epoch"] for r in ev], [r["val"]["per_class"][name]["map50"] or 0 for r in ev], "--", label=f"{name} @0.5")
    ax[1].set_xlabel("epoch"), ax[1].set_ylabel("val mAP (EMA weights)"), ax[1].set_ylim(0, 1), ax[1].grid(alpha=0.3)
    if ev:
        ax[1].legend(fontsize=8)
    fig.tight_layout()
    tmp = path.with_suffix(".tmp.png")
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    os.replace(tmp, path)


def train(cfg: DetectorTrainConfig, config_dir: Path, resume: bool = True, progress=None, log_fn=print, stop_after_epoch: int = 0) -> dict:
    """Trains (or resumes) into cfg.out_dir; returns the summary of the last epoch.

    ``stop_after_epoch`` > 0 ends this call after that epoch (as an interruption would); the
    same call without it resumes from the checkpoint and continues the same schedule."""
    torch.set_num_threads(cfg.threads)
    out = Path(cfg.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    mc = cfg.model
    data = _load_data(cfg, config_dir, progress, log_fn)
    torch.manual_seed(cfg.seed)
    model = build_detector(mc, len(data.names))
    ckpt_path = out / CHECKPOINT
    if cfg.init_from and not (resume and ckpt_path.exists()):
        _init_weights(model, _resolve(cfg.init_from, config_dir), data.train_cache, mc, log_fn)
        v = evaluate(model, data.val_cache, data.val_split, data.val_gt)  # the start point's figure, for the record
        (out / "init_val.json").write_text(json.dumps(v, indent=1))
        log_fn(f"val at init: mAP50 {v['map50']:.3f} " + " ".join(f"{n} {pc['map50'] or 0:.3f}" for n, pc in v["per_class"].items()))
    run = _Run(cfg, data, model, EMA(model, cfg.optim.ema_decay), _optimizer(model, cfg.optim), progress)
    start_epoch, log, best = 0, [], -1.0
    if resume and ckpt_path.exists():
        start_epoch, best, run.elapsed_before = _restore(run, ckpt_path)
        log = json.loads((out / "train_log.json").read_text()) if (out / "train_log.json").exists() else []
        log = [r for r in log if r["epoch"] <= start_epoch]
        log_fn(f"resumed from {ckpt_path} at epoch {start_epoch}")
    log_fn(
        f"model: {count_parameters(model) / 1e6:.2f} M parameters, input {mc.input_width}x{mc.input_height}, "
        f"{run.iters_per_epoch} iterations/epoch, {cfg.optim.epochs} epochs"
    )
    summary = log[-1] if log else {}
    run.t0 = time.time()
    for epoch in range(start_epoch, cfg.optim.epochs):
        record = _train_epoch(run, epoch)
        last = epoch + 1 == cfg.optim.epochs
        over_time = cfg.max_minutes > 0 and run.elapsed_s() / 60 > cfg.max_minutes
        if (epoch + 1) % cfg.eval_every == 0 or last or over_time:
            record["val"] = evaluate(run.ema.model, data.val_cache, data.val_split, data.val_gt)
        log.append(record)
        best = _checkpoint(run, epoch, record, best, out)
        _write_log(log, out)
        log_fn(_epoch_message(epoch, record, run.elapsed_s()))
        summary = record
        if stop_after_epoch and epoch + 1 >= stop_after_epoch and not last:
            log_fn(f"stopping after epoch {epoch + 1} as asked; rerun to resume")
            break
        if over_time and not last:
            log_fn(f"stopping: max_minutes {cfg.max_minutes} reached; rerun the same command to resume")
            break
    return summary


@dataclass
class _Data:
    names: list
    train_cache: LetterboxCache
    val_cache: LetterboxCache
    val_split: object
    val_gt: object


def _load_data(cfg: DetectorTrainConfig, config_dir: Path, progress, log_fn) -> _Data:
    from hybrid_vio.eval.detection_metrics import load_coco_ground_truth

    root = _resolve(cfg.data.root, config_dir)
    if not root.is_dir():
        raise InputError(f"data.root: folder {root} not found")
    mc, names = cfg.model, list(cfg.class_names)
    t_start = time.time()
    train_split = read_coco(root / cfg.data.train_annotations, names, cfg.data.max_train_images)
    val_split = read_coco(root / cfg.data.val_annotations, names, cfg.data.max_val_images)
    train_cache = _train_pool(
        cfg,
        config_dir,
        LetterboxCache(train_split, root / cfg.data.train_images, mc.input_width, mc.input_height, cfg.data.cache_dir, progress),
        progress,
        log_fn,
    )
    val_cache = LetterboxCache(val_split, root / cfg.data.val_images, mc.input_width, mc.input_height, cfg.data.cache_dir, progress)
    val_gt = load_coco_ground_truth(root / cfg.data.val_annotations)
    log_fn(f"data: {len(train_cache)} train / {len(val_cache)} val images cached in {time.time() - t_start:.1f} s")
    return _Data(names, train_cache, val_cache, val_split, val_gt)


def _optimizer(model, optim) -> torch.optim.Optimizer:
    decay, no_decay = [], []
    for _, p in model.named_parameters():
        (no_decay if p.ndim <= 1 else decay).append(p)
    return torch.optim.AdamW(
        [{"params": decay, "weight_decay": optim.weight_decay}, {"params": no_decay, "weight_decay": 0.0}], lr=optim.lr
    )


class _Run:
    """What one training call holds: data, model, EMA, optimiser, loss, augmentation, schedule."""

    def __init__(self, cfg: DetectorTrainConfig, data: _Data, model, ema, opt, progress):
        mc = cfg.model
        self.cfg, self.data, self.model, self.ema, self.opt, self.progress = cfg, data, model, ema, opt, progress
        pts, strides = points(mc.input_height, mc.input_width)
        self.criterion = DetectionLoss(pts, strides, mc.level_ranges, len(data.names), mc.center_radius)
        self.augment = UnderwaterAugment(cfg.augment)
        self.iters_per_epoch = max(1, len(data.train_cache) // cfg.optim.batch_size)
        self.total_iters = self.iters_per_epoch * cfg.optim.epochs
        self.elapsed_before = 0.0  # training seconds of earlier calls (resume)
        self.t0 = time.time()

    def elapsed_s(self) -> float:
        return self.elapsed_before + time.time() - self.t0

    def budget_spent(self) -> bool:
        return self.cfg.max_minutes > 0 and self.elapsed_s() > 60 * self.cfg.max_minutes


def _restore(run: _Run, ckpt_path: Path) -> tuple[int, float, float]:
    """Model, EMA and optimiser from the checkpoint; (epoch, best mAP50, training seconds)."""
    try:
        state = torch.load(ckpt_path, map_location="cpu", weights_only=True)
        run.model.load_state_dict(state["model"])
        run.ema.model.load_state_dict(state["ema"])
        run.ema.updates = int(state["ema_updates"])
        run.opt.load_state_dict(state["optimizer"])
    except Exception as exc:  # torch raises RuntimeError, KeyError, UnpicklingError ...
        raise ModelError(f"{ckpt_path}: checkpoint does not match this config ({exc})") from None
    return int(state["epoch"]), float(state["best_map50"]), float(state["train_seconds"])


def _batch(run: _Run, idx, rng):
    """One augmented batch: mosaic or jittered samples, then the underwater augmentation."""
    cache, aug = run.data.train_cache, run.cfg.augment
    imgs, bxs, lbs = [], [], []
    for i in idx:
        if rng.random() < aug.mosaic:
            others = rng.integers(0, len(cache), 3)
            img, b, l = mosaic_sample(cache, [int(i), *map(int, others)], rng, aug)
        else:
            img, b, l = jitter_sample(cache.images[i], cache.boxes[i], cache.labels[i], rng, aug)
        imgs.append(img), bxs.append(torch.from_numpy(b)), lbs.append(torch.from_numpy(l))
    return normalise(run.augment(to_input(np.stack(imgs))), MEAN, STD), bxs, lbs


def _train_epoch(run: _Run, epoch: int) -> dict:
    cfg = run.cfg
    rng = np.random.default_rng(cfg.seed * 1000 + epoch)
    torch.manual_seed(cfg.seed * 1000 + epoch)
    run.model.train()
    order = rng.permutation(len(run.data.train_cache))
    sums = {"loss": 0.0, "cls": 0.0, "box": 0.0, "ctr": 0.0}
    it_range = range(run.iters_per_epoch)
    bar = run.progress(it_range, desc=f"epoch {epoch + 1}/{cfg.optim.epochs}", leave=False) if run.progress else it_range
    te = time.time()
    for it in bar:
        x, bxs, lbs = _batch(run, order[it * cfg.optim.batch_size : (it + 1) * cfg.optim.batch_size], rng)
        step = epoch * run.iters_per_epoch + it
        # with a wall-clock budget the cosine follows whichever runs out first, iterations or
        # minutes, so a run cut by the budget still ends annealed (deterministic only without one)
        frac = step / run.total_iters
        if cfg.max_minutes > 0:
            frac = max(frac, run.elapsed_s() / (60 * cfg.max_minutes))
        lr = _lr(step, frac, cfg.optim)
        for g in run.opt.param_groups:
            g["lr"] = lr
        losses = run.criterion(run.model(x), bxs, lbs)
        run.opt.zero_grad(set_to_none=True)
        losses["loss"].backward()
        torch.nn.utils.clip_grad_norm_(run.model.parameters(), cfg.optim.grad_clip)
        run.opt.step()
        run.ema.update(run.model)
        for k in sums:
            sums[k] += float(losses[k].detach()) if torch.is_tensor(losses[k]) else float(losses[k])
        if run.budget_spent():
            break  # budget spent: finish this epoch's bookkeeping and stop
        if run.progress:
            bar.set_postfix(loss=f"{float(losses['loss']):.3f}", lr=f"{lr:.2e}")
    return {
        "epoch": epoch + 1,
        **{k: v / (it + 1) for k, v in sums.items()},
        "iterations": it + 1,
        "lr": lr,
        "epoch_seconds": round(time.time() - te, 1),
    }


def _checkpoint(run: _Run, epoch: int, record: dict, best: float, out: Path) -> float:
    """Writes last.pt (and best.pt when the EMA's val mAP50 improved); returns the best so far."""
    cfg = run.cfg
    state = {
        "model": run.model.state_dict(),
        "ema": run.ema.model.state_dict(),
        "ema_updates": run.ema.updates,
        "optimizer": run.opt.state_dict(),
        "epoch": epoch + 1,
        "best_map50": best,
        "train_seconds": run.elapsed_s(),
        "config": json.dumps(asdict(cfg)),
    }
    if "val" in record and record["val"]["map50"] > best:
        best = record["val"]["map50"]
        state["best_map50"] = best
        _save(
            {"model": run.ema.model.state_dict(), "epoch": epoch + 1, "val": json.dumps(record["val"]), "config": json.dumps(asdict(cfg))},
            out / BEST,
        )
    _save(state, out / CHECKPOINT)
    return best


def _write_log(log: list, out: Path) -> None:
    tmp = out / "train_log.json.tmp"
    tmp.write_text(json.dumps(log, indent=1))
    os.replace(tmp, out / "train_log.json")
    plot_curves(log, out / "curves.png")


def _epoch_message(epoch: int, record: dict, train_seconds: float) -> str:
    msg = (
        f"epoch {epoch + 1}: loss {record['loss']:.3f} (cls {record['cls']:.3f} box {record['box']:.3f} "
        f"ctr {record['ctr']:.3f}) {record['epoch_seconds']} s"
    )
    if "val" in record:
        v = record["val"]
        msg += f" | val mAP50 {v['map50']:.3f} mAP50-95 {v['map50_95']:.3f} " + " ".join(
            f"{n} {pc['map50'] or 0:.3f}" for n, pc in v["per_class"].items()
        )
    return msg + f" | {train_seconds / 60:.1f} min total"


def _train_pool(cfg: DetectorTrainConfig, config_dir: Path, uodd: LetterboxCache, progress, log_fn):
    """UODD train alone, or with the extra sets of data.extra_train (oversampled extra_repeat x)."""
    if not cfg.data.extra_train:
        return uodd
    caches, repeats = [uodd], [1]
    for entry in cfg.data.extra_train:
        for folder in coco_sets_under(_resolve(entry, config_dir)):
            split = read_coco(folder / "annotations.json", list(cfg.class_names))
            caches.append(LetterboxCache(split, folder, cfg.model.input_width, cfg.model.input_height, cfg.data.cache_dir, progress))
            repeats.append(cfg.data.extra_repeat)
    n_extra = sum(len(c) for c in caches[1:])
    log_fn(f"data: + {n_extra} images from {len(caches) - 1} extra sets, each shown {cfg.data.extra_repeat}x per epoch")
    return TrainPool(caches, repeats)


def _init_weights(model: torch.nn.Module, path: Path, pool, mc, log_fn, calib_images: int = 64) -> None:
    """Starts a fresh run from an exported detector (.onnx: fused weights, BatchNorm
    re-calibrated on the first training images) or from a checkpoint (.pt: its EMA weights)."""
    if not path.is_file():
        raise InputError(f"init_from: file {path} not found")
    if path.suffix == ".onnx":
        from detection_training.onnx_weights import calibrate_batchnorm, load_onnx_weights

        load_onnx_weights(model, path, (mc.input_height, mc.input_width))
        step = max(1, len(pool) // calib_images)
        batch = np.stack([pool.images[i] for i in range(0, len(pool), step)][:calib_images])
        calibrate_batchnorm(model, normalise(to_input(batch), MEAN, STD))
    else:
        try:
            state = torch.load(path, map_location="cpu", weights_only=True)
            model.load_state_dict(state["ema"] if "ema" in state else state["model"])
        except Exception as exc:  # torch raises RuntimeError, KeyError, UnpicklingError ...
            raise ModelError(f"init_from: {path}: not a checkpoint of this model ({type(exc).__name__}: {exc})") from None
    log_fn(f"initialised from {path}")


def _lr(step: int, frac: float, o) -> float:
    """Linear warm-up over warmup_iters, then cosine over the run's progress fraction."""
    if step < o.warmup_iters:
        return o.lr * (0.01 + 0.99 * step / o.warmup_iters)
    t = frac
    return o.lr * (o.min_lr_ratio + (1 - o.min_lr_ratio) * 0.5 * (1 + math.cos(math.pi * min(t, 1.0))))
