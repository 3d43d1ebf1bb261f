"""Typed training config of the species detector (configs/train/detector.yaml)."""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True)
class DataConfig:
    root: str  # folder with train/, val/, annotations/ (COCO); relative paths are resolved from the config's folder
    train_images: str = "train"
    train_annotations: str = "annotations/instances_train.json"
    val_images: str = "val"
    val_annotations: str = "annotations/instances_val.json"
    cache_dir: str = "~/.cache/hybrid_vio/uodd_cache"  # decoded, letterboxed images; outside the repo
    max_train_images: int = 0  # 0 = all (smoke tests use a handful)
    max_val_images: int = 0
    # more training sets beside UODD train (simulator renders): folders holding annotations.json
    # and their images, or folders of such folders; relative paths from the config's folder
    extra_train: list[str] = field(default_factory=list)
    extra_repeat: int = 1  # each extra image appears this many times per epoch (oversampling)

    def validate(self) -> None:
        if self.max_train_images < 0 or self.max_val_images < 0:
            raise ValueError("data.max_*_images must be >= 0")
        if self.extra_repeat < 1:
            raise ValueError(f"data.extra_repeat must be >= 1, got {self.extra_repeat}")


@dataclass(frozen=True)
class ModelConfig:
    input_width: int = 320
    input_height: int = 256
    widths: list[int] = field(default_factory=lambda: [16, 32, 64, 128, 192])  # stem, s4, s8, s16, s32
    depths: list[int] = field(default_factory=lambda: [1, 2, 2, 1])  # residual blocks at s4, s8, s16, s32
    fpn_channels: int = 64
    # an object goes to the level whose range holds its largest centre-to-side distance (input px)
    level_ranges: list[float] = field(default_factory=lambda: [0.0, 32.0, 64.0, 1.0e8])
    center_radius: float = 1.5  # centre sampling radius in strides

    def validate(self) -> None:
        if self.input_width % 32 or self.input_height % 32:
            raise ValueError(f"model.input_width/height must be multiples of 32, got {self.input_width}x{self.input_height}")
        if len(self.widths) != 5 or len(self.depths) != 4:
            raise ValueError("model.widths needs 5 entries and model.depths 4")
        if len(self.level_ranges) != 4:
            raise ValueError("model.level_ranges needs 4 entries (3 levels)")


@dataclass(frozen=True)
class AugmentConfig:
    hflip: float = 0.5
    vflip: float = 0.0
    scale_min: float = 0.7
    scale_max: float = 1.3
    colour_cast: float = 0.8  # probability of a per-channel gain + kornia colour jiggle
    haze: float = 0.4  # probability of blending towards a water colour
    haze_max: float = 0.4  # strongest blend weight
    blur: float = 0.2
    noise: float = 0.2
    noise_std: float = 0.03
    mosaic: float = 0.0  # probability of a 2x2 mosaic sample

    def validate(self) -> None:
        for name in ("hflip", "vflip", "colour_cast", "haze", "blur", "noise", "mosaic"):
            v = getattr(self, name)
            if not 0.0 <= v <= 1.0:
                raise ValueError(f"augment.{name} is a probability in [0, 1], got {v}")
        if not 0.0 < self.scale_min <= self.scale_max:
            raise ValueError(f"augment.scale_min/max must satisfy 0 < min <= max, got {self.scale_min}, {self.scale_max}")


@dataclass(frozen=True)
class OptimConfig:
    epochs: int = 30
    batch_size: int = 16
    lr: float = 2.0e-3
    weight_decay: float = 0.05
    warmup_iters: int = 300
    min_lr_ratio: float = 0.05
    ema_decay: float = 0.998
    grad_clip: float = 10.0

    def validate(self) -> None:
        if self.epochs < 1 or self.batch_size < 1:
            raise ValueError("optim.epochs and optim.batch_size must be >= 1")


@dataclass(frozen=True)
class DetectorTrainConfig:
    data: DataConfig
    out_dir: str  # checkpoints, log, curves (relative paths: from the current directory)
    model: ModelConfig = field(default_factory=ModelConfig)
    augment: AugmentConfig = field(default_factory=AugmentConfig)
    optim: OptimConfig = field(default_factory=OptimConfig)
    class_names: list[str] = field(default_factory=lambda: ["sea_cucumber", "sea_urchin", "scallop"])
    seed: int = 0
    threads: int = 2
    eval_every: int = 2  # epochs between val mAP evaluations (the last epoch is always evaluated)
    max_minutes: float = 0.0  # 0 = no limit (deterministic); else a wall-clock budget: the LR cosine ends with it and training stops there
    model_version: str = "0.1.0"
    # weights to start a fresh run from: an exported detector (.onnx) or a checkpoint (.pt); a
    # resumed run reads its own last.pt instead. Relative paths from the config's folder.
    init_from: str = ""

    def validate(self) -> None:
        if not self.class_names:
            raise ValueError("class_names must not be empty")
        if self.threads < 1 or self.eval_every < 1:
            raise ValueError("threads and eval_every must be >= 1")
