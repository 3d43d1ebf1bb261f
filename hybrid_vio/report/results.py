"""Typed inputs of the survey report: one frozen dataclass per section, or :class:`NotRun`.

Each section of the report is drawn by one function from one of these (sections.py); a stage
that does not exist yet in this build (the census, loop closure, the reconstruction) is a
``NotRun`` that says why, and the report says so in words instead of showing a number. When
that stage lands, it returns its own result type here and its section function replaces the
``NotRun`` text: nothing else in the report changes.
"""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True)
class NotRun:
    """A section whose producer did not run: ``reason`` is shown as is."""

    reason: str


@dataclass(frozen=True)
class Figure:
    """A PNG beside the report (``file``, relative to the report folder) and its caption."""

    file: str
    caption: str


@dataclass(frozen=True)
class SurveyMeta:
    sequence: str
    source_format: str
    config: str
    run_folder: str  # relative to the report folder
    mode: str  # stereo | mono
    versions: dict  # run.json "versions"
    command: str  # the command line that made the report
    created_utc: str


@dataclass(frozen=True)
class HealthResult:
    """The run's own judgement (run.json): status, reasons, counts, timing."""

    status: str  # ok | degraded | failed
    reasons: tuple[str, ...]
    frames: int
    keyframes: int
    initialised_frames: int
    reinitialisations: int
    segments: int
    gaps: int  # IMU + visual gaps the estimator saw
    divergences: int
    visual_gap_s: float
    missing_images: int
    sequence_s: float
    wall_s: float
    realtime_factor: float
    realtime_factor_cpu: float
    total_ms_median: float
    total_ms_p99: float
    warnings: tuple[str, ...] = ()
    event_counts: tuple[tuple[str, int], ...] = ()  # (kind, count), most frequent first


@dataclass(frozen=True)
class AccuracyResult:
    """ATE/RPE against the sequence's ground truth, as ``hvio eval traj`` computes them."""

    ground_truth: str
    alignment: str
    matched_poses: int
    path_length_m: float
    ate_rmse_m: float
    ate_mean_m: float
    ate_max_m: float
    ate_percent_of_path: float
    ate_rot_rmse_deg: float
    rpe: tuple[tuple[str, float, float], ...]  # (delta label, trans RMSE m, rot RMSE deg)
    warnings: tuple[str, ...] = ()
    figure: Figure | None = None  # top view and error over time (hvio eval traj --plot)


@dataclass(frozen=True)
class DetectionExample:
    frame_t_ns: int
    image: Figure
    detections: tuple[tuple[str, float], ...]  # (species, score), best first


@dataclass(frozen=True)
class DetectionTruth:
    """Where the recording carries boxes of the animals in view (the simulator's annotations.json):
    the animals visible on the same keyframes and the detector's COCO mAP@0.5 on them."""

    source: str
    visible_per_species: tuple[int, ...]  # boxes on the examined keyframes, same order as species
    map50: float | None  # None: no box to score
    map50_per_species: tuple[float | None, ...]


@dataclass(frozen=True)
class DetectionResult:
    """The shipped species detector on the keyframes: detections, not a census of animals (the
    same animal is seen on many keyframes and counted on each)."""

    model: str
    model_version: str
    score_threshold: float
    frames_examined: int
    frames_with_detections: int
    species: tuple[str, ...]
    detections_per_species: tuple[int, ...]
    frames_per_species: tuple[int, ...]  # keyframes on which the species was detected at least once
    mean_ms_per_frame: float
    examples: tuple[DetectionExample, ...] = ()
    csv_file: str = ""  # per-keyframe counts, relative to the report folder
    keyframe_counts: tuple[tuple[int, tuple[int, ...]], ...] = ()  # (t_ns, detections per species)
    truth: DetectionTruth | None = None


@dataclass(frozen=True)
class SurveyReport:
    meta: SurveyMeta
    health: HealthResult
    trajectory: Figure | NotRun
    accuracy: AccuracyResult | NotRun
    detections: DetectionResult | NotRun
    census: object  # report/census.py CensusResult, or NotRun (issue #21: Table 2, density map, grid)
    loops: object  # report/loops.py LoopResult, or NotRun (loop.enabled off)
    specimens: object  # report/specimens.py SpecimensResult, or NotRun
    files: tuple[tuple[str, str], ...] = field(default=())  # (file, what it holds), relative to the report
