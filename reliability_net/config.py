"""The training config of reliability_net (configs/train/reliability.yaml), strict keys."""

from __future__ import annotations

from dataclasses import dataclass, field

from hybrid_vio.jobs.executor import BACKENDS
from reliability_net.dataset import Truth, TruthKind
from reliability_net.train import TrainOptions

SCENES = ("tank_survey", "pool_repetitive", "harbor_turbid", "agile_blur", "blackout")


@dataclass(frozen=True)
class ReliabilityTrainConfig:
    scenes: list[str] = field(default_factory=lambda: list(SCENES))
    train_seeds: list[int] = field(default_factory=lambda: [100])  # >= 100: never evaluated
    dev_seeds: list[int] = field(default_factory=lambda: [1])  # validation (the bench's seeds 1-6)
    dev_scenes: list[str] | None = None  # scenes of the dev runs; None: every training scene
    duration_s: float = 6.0
    # The seabed point of a track's true error (reliability_net/dataset.py Truth): "ray", window
    # 0 the track's first ray, N the ray N frames earlier; "landmark", the mean of the track's
    # seabed points within N frames either side (0: the whole track).
    truth_kind: str = "ray"
    truth_window_frames: int = 0
    # Copies of each training observation of a scene in the replay buffer (default 1): a scene
    # with few observations (mono harbor_turbid) is otherwise a small share of every minibatch.
    scene_repeats: dict[str, int] = field(default_factory=dict)
    scale: float = 1.0
    rounds: int = 2  # collect with the current weight, train, export; again with the new one
    workers: int = 2
    # Where the collection jobs run (hybrid_vio/jobs): "local" (a pool of `workers` processes)
    # or "ray" (a one-node Ray, or the cluster at `address`).
    executor: str = "local"
    address: str = ""
    sim_cache: str = "runs/train/reliability_sim"  # relative to the working directory
    model_version: str = "1.0.0"
    train: TrainOptions = field(default_factory=TrainOptions)

    def validate(self) -> None:
        unknown = [s for s in [*self.scenes, *(self.dev_scenes or [])] if s not in SCENES]
        if unknown:
            raise ValueError(f"scenes, dev_scenes: unknown scene {unknown[0]!r} (known: {', '.join(SCENES)})")
        bad = {k: v for k, v in self.scene_repeats.items() if k not in self.scenes or v < 1}
        if bad:
            k, v = next(iter(bad.items()))
            raise ValueError(f"scene_repeats: {k!r}: {v} (needs a training scene and a count >= 1)")
        if self.dev_scenes is not None and not self.dev_scenes:
            raise ValueError("dev_scenes: empty (leave it out for every training scene)")
        low = [s for s in self.train_seeds if s < 100]
        if low:
            raise ValueError(f"train_seeds: seed {low[0]} < 100 (seeds below 100 are evaluation seeds)")
        if set(self.train_seeds) & set(self.dev_seeds):
            raise ValueError("dev_seeds: overlaps train_seeds")
        if self.executor not in BACKENDS:
            raise ValueError(f"executor: {self.executor!r} (known: {', '.join(BACKENDS)})")
        if self.address and self.executor != "ray":
            raise ValueError(f"address: {self.address!r} needs executor: ray")
        if self.rounds < 1:
            raise ValueError(f"rounds: {self.rounds} < 1")
        if self.truth_kind not in {k.value for k in TruthKind}:
            raise ValueError(f"truth_kind: {self.truth_kind!r} (known: {', '.join(k.value for k in TruthKind)})")
        if self.truth_window_frames < 0:
            raise ValueError(f"truth_window_frames: {self.truth_window_frames} < 0")
        if not self.duration_s > 0 or not self.scale > 0:
            raise ValueError("duration_s, scale: must be positive")

    @property
    def truth(self) -> Truth:
        return Truth(TruthKind(self.truth_kind), self.truth_window_frames)
