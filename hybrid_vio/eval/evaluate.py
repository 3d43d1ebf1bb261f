"""One evaluation of an estimate against a ground truth: associate, align, ATE, RPE (pure).

The CLI, the suite and the tests all call :func:`evaluate_trajectory`, so a number in a suite
table is by construction the number ``hvio eval traj`` prints for the same pair.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from hybrid_vio.errors import InputError
from hybrid_vio.eval.alignment import ALIGN_MODES, Alignment, align
from hybrid_vio.eval.association import DEFAULT_T_MAX_DIFF_S, PosePair, associate
from hybrid_vio.eval.metrics import DELTA_UNITS, AteResult, RpeResult, ate, rpe
from hybrid_vio.trajectory import Trajectory

DEFAULT_ALIGN = "se3"  # published VIO/SLAM tables (EuRoC) use SE(3)-aligned ATE


@dataclass(frozen=True)
class RpeDelta:
    value: float
    unit: str  # "frames" | "m"

    def __post_init__(self) -> None:
        if self.unit not in DELTA_UNITS:
            raise InputError(f"RPE delta unit must be one of {DELTA_UNITS}, got '{self.unit}'")
        if self.unit == "frames" and (self.value != int(self.value) or self.value < 1):
            raise InputError(f"RPE delta in frames must be an integer >= 1, got {self.value}")
        if self.unit == "m" and not self.value > 0:
            raise InputError(f"RPE delta in metres must be > 0, got {self.value}")

    @staticmethod
    def parse(text: str) -> RpeDelta:
        """'10f' / '10' -> 10 frames, '1m' / '0.5m' -> metres."""
        s = text.strip().lower()
        try:
            if s.endswith("m"):
                return RpeDelta(float(s[:-1]), "m")
            if s.endswith("f"):
                s = s[:-1]
            return RpeDelta(float(s), "frames")
        except ValueError:
            raise InputError(f"--rpe '{text}': expected a frame count like '1f' or a distance like '1m'") from None

    def label(self) -> str:
        return (f"{int(self.value)} frame{'s' if self.value != 1 else ''}") if self.unit == "frames" else f"{self.value:g} m"


@dataclass(frozen=True)
class EvalOptions:
    align: str = DEFAULT_ALIGN
    t_max_diff_s: float = DEFAULT_T_MAX_DIFF_S
    t_offset_s: float = 0.0
    align_first: int | None = None  # align on the first n matches only
    rpe_deltas: tuple[RpeDelta, ...] = (RpeDelta(1, "frames"),)
    rpe_pairs_from: str = "est"  # evo's default: distance pairs on the estimate's path

    def __post_init__(self) -> None:
        if self.align not in ALIGN_MODES:
            raise InputError(f"unknown alignment '{self.align}' (choose one of {', '.join(ALIGN_MODES)})")


@dataclass(frozen=True)
class TrajectoryEvaluation:
    options: EvalOptions
    gt_source: str
    est_source: str
    n_gt: int
    n_est: int
    pair: PosePair  # matched, estimate aligned
    alignment: Alignment
    ate: AteResult
    rpe: tuple[RpeResult, ...]
    rpe_skipped: tuple[str, ...] = field(default=())  # deltas that found no pair, with the reason
    gt_path_length_m: float = 0.0  # along the matched ground-truth poses
    warnings: tuple[str, ...] = field(default=())

    @property
    def ate_percent_of_path(self) -> float:
        return 100.0 * self.ate.trans.rmse / self.gt_path_length_m if self.gt_path_length_m > 0 else float("nan")

    def summary(self) -> dict:
        """Plain JSON-able numbers (no per-pose arrays)."""
        o = self.options
        return {
            "header": header_dict(o),
            "ground_truth": self.gt_source,
            "estimate": self.est_source,
            "poses": {"ground_truth": self.n_gt, "estimate": self.n_est, "matched": len(self.pair)},
            "alignment": {
                "mode": self.alignment.mode,
                "scale": self.alignment.s,
                "yaw_deg": float(np.degrees(self.alignment.yaw_rad)),
                "sim3_matrix": self.alignment.matrix().tolist(),
                "aligned_on_first": o.align_first,
            },
            "gt_path_length_m": self.gt_path_length_m,
            "ate_trans_m": self.ate.trans.as_dict(),
            "ate_rot_rad": self.ate.rot.as_dict(),
            "ate_rmse_percent_of_path": self.ate_percent_of_path,
            "rpe": [
                {
                    "delta": r.delta,
                    "delta_unit": r.delta_unit,
                    "pairs_from": r.pairs_from,
                    "trans_m": r.trans.as_dict(),
                    "rot_rad": r.rot.as_dict(),
                }
                for r in self.rpe
            ],
            "rpe_skipped": list(self.rpe_skipped),
            "warnings": list(self.warnings),
        }


def header_dict(o: EvalOptions) -> dict:
    return {
        "alignment": o.align,
        "aligned_on_first": o.align_first,
        "association": "nearest stamp (evo associate_trajectories)",
        "t_max_diff_s": o.t_max_diff_s,
        "t_offset_s": o.t_offset_s,
        "rpe_pairs": f"consecutive (not all pairs); distance pairs on the {o.rpe_pairs_from} path",
        "units": {"translation": "m", "rotation": "rad", "time": "s"},
    }


def header_lines(o: EvalOptions) -> list[str]:
    first = f" on the first {o.align_first} matches" if o.align_first else ""
    return [
        f"alignment: {o.align}{first} (Umeyama for se3/sim3; posyaw = translation + yaw)",
        f"association: nearest stamp within t_max_diff = {o.t_max_diff_s} s, estimate offset t_offset = {o.t_offset_s} s (evo's rule)",
        f"RPE: consecutive pairs, deltas {', '.join(d.label() for d in o.rpe_deltas)}; distance pairs on the {o.rpe_pairs_from} path",
        "units: translation m, rotation rad (deg where labelled), time s",
    ]


def evaluate_trajectory(
    gt: Trajectory, est: Trajectory, options: EvalOptions = EvalOptions(), skip_empty_rpe: bool = False
) -> TrajectoryEvaluation:
    """Associate, align and measure. ``skip_empty_rpe``: a delta that finds no pose pair is
    reported in ``rpe_skipped`` instead of raising (for defaults on short runs)."""
    pair = associate(gt, est, options.t_max_diff_s, options.t_offset_s)
    al = align(pair.p_est, pair.p_gt, options.align, options.align_first)
    p, R = al.apply(pair.p_est, pair.R_est)
    aligned = pair.with_estimate(p, R)
    rpes, skipped = [], []
    for d in options.rpe_deltas:
        try:
            rpes.append(rpe(aligned, d.value, d.unit, options.rpe_pairs_from))
        except InputError as exc:
            if not skip_empty_rpe:
                raise
            skipped.append(f"{d.label()}: {exc}")
    warnings = [*gt.notes, *est.notes]  # what the readers let through (repeated stamps), said once here
    if gt.frame != est.frame:
        warnings.append(
            f"the ground truth tracks frame '{gt.frame}' and the estimate frame '{est.frame}': "
            "errors include the offset between the two frames"
        )
    gt_len = float(np.linalg.norm(np.diff(pair.p_gt, axis=0), axis=1).sum()) if len(pair) > 1 else 0.0
    return TrajectoryEvaluation(
        options, gt.source, est.source, len(gt), len(est), aligned, al, ate(aligned), tuple(rpes), tuple(skipped), gt_len, tuple(warnings)
    )
