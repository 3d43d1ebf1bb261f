"""Front-end bench: track precision, lifetime, features per frame, weight-vs-error correlation
and speed, on an ASL sequence with ground truth (issue 6, acceptance 1, 2 and 4).

Truth is computed here, independently of the code under test (OpenCV's own camera models,
numpy), from the agreed simulator output:
  mav0/state_groundtruth_estimate0/data.csv   body poses T_w_b (ns, p xyz, q wxyz, ...)
  mav0/cam{0,1}/sensor.yaml                    EuRoC calibration (T_BS = T_b_c)
  mav0/cam0/depth/<t_ns>.png                   16-bit depth along the optical axis, mm, 0 = none
A feature at pixel u in frame a is lifted with the depth of frame a, moved with the true poses
and projected into frame b (and into cam1 for stereo); it is occluded if frame b's depth there
disagrees by more than 5 %.

  .venv/bin/python bench/bench_frontend.py SEQUENCE_DIR [--config configs/runtime/default.yaml]
  .venv/bin/python bench/bench_frontend.py --synthetic /tmp/plane --turbidity 0.3 --particles 8
  .venv/bin/python bench/bench_frontend.py ../shared/data/euroc_v101_micro --epipolar   (real stereo)
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np
import yaml
from scipy.spatial.transform import Rotation, Slerp
from scipy.stats import spearmanr

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from hybrid_vio import _runtime as rt  # noqa: E402
from hybrid_vio.errors import InputError  # noqa: E402

# Columns of the evidence array: the order of hvio::FeatureEvidence (core/features.h).
EVIDENCE_NAMES = (
    "rms_contrast",
    "gradient_snr",
    "fb_error_px",
    "track_length",
    "stereo_residual_px",
    "reprojection_rms_px",
    "patch_mean",
    "patch_saturation",
)


# OpenCV's default undistortion stops after 5 iterations: far from exact in the corners of a
# strongly distorted image. Truth needs the exact inverse.
_EXACT = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 200, 1e-14)


# ---------------------------------------------------------------- truth (independent of hvio)
@dataclass
class Cam:
    K: np.ndarray
    D: np.ndarray
    model: str  # radtan | equidistant | none
    T_b_c: np.ndarray
    width: int
    height: int

    @staticmethod
    def from_sensor_yaml(path: Path) -> Cam:
        text = "\n".join(line for line in path.read_text().splitlines() if not line.startswith("%YAML"))
        y = yaml.safe_load(text)
        fu, fv, cu, cv = y["intrinsics"]
        model = {"radial-tangential": "radtan", "radtan": "radtan", "equidistant": "equidistant", "none": "none"}.get(y["distortion_model"])
        if model is None:
            raise InputError(f"{path}: distortion_model '{y['distortion_model']}' unknown")
        return Cam(
            K=np.array([[fu, 0, cu], [0, fv, cv], [0, 0, 1.0]]),
            D=np.array(y.get("distortion_coefficients", [0, 0, 0, 0]), np.float64),
            model=model,
            T_b_c=np.array(y["T_BS"]["data"], np.float64).reshape(4, 4),
            width=int(y["resolution"][0]),
            height=int(y["resolution"][1]),
        )

    def project(self, p_c: np.ndarray) -> np.ndarray:
        """[N, 3] camera-frame points -> [N, 2] pixels (NaN behind the camera)."""
        out = np.full((len(p_c), 2), np.nan)
        front = p_c[:, 2] > 1e-6
        if front.any():
            obj = p_c[front].reshape(-1, 1, 3).astype(np.float64)
            z = np.zeros(3)
            if self.model == "equidistant":
                uv, _ = cv2.fisheye.projectPoints(obj, z, z, self.K, self.D)
            else:
                uv, _ = cv2.projectPoints(obj, z, z, self.K, self.D if self.model == "radtan" else None)
            out[front] = uv.reshape(-1, 2)
        return out

    def normalised(self, uv: np.ndarray) -> np.ndarray:
        """[N, 2] pixels -> [N, 2] undistorted normalised coordinates."""
        pts = uv.reshape(-1, 1, 2).astype(np.float64)
        if self.model == "equidistant":
            xy = cv2.fisheye.undistortPoints(pts, self.K, self.D, criteria=_EXACT)
        else:
            xy = cv2.undistortPoints(
                pts, self.K, self.D if self.model == "radtan" else np.zeros(4), R=np.eye(3), P=np.eye(3), criteria=_EXACT
            )
        return xy.reshape(-1, 2)


def read_groundtruth(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """EuRoC state_groundtruth_estimate0/data.csv -> (t_ns, p_w_b [N,3], q_w_b xyzw [N,4])."""
    rows = [line.split(",") for line in path.read_text().splitlines() if line.strip() and not line.startswith("#")]
    if not rows:
        raise InputError(f"{path}: no ground-truth rows")
    t = np.array([int(r[0]) for r in rows], np.int64)
    vals = np.array([[float(x) for x in r[1:8]] for r in rows])
    q_xyzw = vals[:, [4, 5, 6, 3]]  # file: qw qx qy qz
    return t, vals[:, :3], q_xyzw


class Poses:
    """T_w_b at any time inside the ground truth (linear in p, slerp in q)."""

    def __init__(self, t_ns: np.ndarray, p: np.ndarray, q_xyzw: np.ndarray) -> None:
        self.t, self.p = t_ns, p
        self.slerp = Slerp((t_ns - t_ns[0]) * 1e-9, Rotation.from_quat(q_xyzw))

    def T_w_b(self, t_ns: int) -> np.ndarray | None:
        if t_ns < self.t[0] or t_ns > self.t[-1]:
            return None
        ts = (t_ns - self.t[0]) * 1e-9
        T = np.eye(4)
        T[:3, :3] = self.slerp([ts]).as_matrix()[0]
        T[:3, 3] = [np.interp(t_ns, self.t, self.p[:, k]) for k in range(3)]
        return T


def sample_depth_m(depth_mm: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """Bilinear depth at sub-pixel positions where all four neighbours have depth, else NaN."""
    h, w = depth_mm.shape
    out = np.full(len(uv), np.nan)
    x0 = np.floor(uv[:, 0]).astype(int)
    y0 = np.floor(uv[:, 1]).astype(int)
    ok = (x0 >= 0) & (y0 >= 0) & (x0 < w - 1) & (y0 < h - 1) & np.isfinite(uv).all(axis=1)
    x0, y0, ax, ay = x0[ok], y0[ok], uv[ok, 0] - x0[ok], uv[ok, 1] - y0[ok]
    d = depth_mm.astype(np.float64)
    q = np.stack([d[y0, x0], d[y0, x0 + 1], d[y0 + 1, x0], d[y0 + 1, x0 + 1]], axis=1)
    val = (1 - ax) * (1 - ay) * q[:, 0] + ax * (1 - ay) * q[:, 1] + (1 - ax) * ay * q[:, 2] + ax * ay * q[:, 3]
    good = (q > 0).all(axis=1)
    res = np.where(good, val * 1e-3, np.nan)
    out[np.flatnonzero(ok)] = res
    return out


class Truth:
    def __init__(self, seq: Path) -> None:
        mav0 = seq / "mav0"
        self.cam0 = Cam.from_sensor_yaml(mav0 / "cam0" / "sensor.yaml")
        self.cam1 = Cam.from_sensor_yaml(mav0 / "cam1" / "sensor.yaml") if (mav0 / "cam1").is_dir() else None
        self.poses = Poses(*read_groundtruth(mav0 / "state_groundtruth_estimate0" / "data.csv"))
        self.depth_dir = mav0 / "cam0" / "depth"
        self._depth: dict[int, np.ndarray | None] = {}

    def depth(self, t_ns: int) -> np.ndarray | None:
        if t_ns not in self._depth:
            p = self.depth_dir / f"{t_ns}.png"
            img = cv2.imread(str(p), cv2.IMREAD_UNCHANGED) if p.is_file() else None
            if img is not None and img.dtype != np.uint16:
                raise InputError(f"{p}: depth must be 16-bit PNG (mm), got {img.dtype}")
            self._depth[t_ns] = img
        return self._depth[t_ns]

    def lift(self, t_ns: int, uv: np.ndarray) -> np.ndarray | None:
        """Pixels of cam0 at t -> world points [N, 3] (NaN without depth)."""
        d = self.depth(t_ns)
        T_w_b = self.poses.T_w_b(t_ns)
        if d is None or T_w_b is None:
            return None
        z = sample_depth_m(d, uv)
        xy = self.cam0.normalised(uv)
        p_c = np.concatenate([xy, np.ones((len(uv), 1))], axis=1) * z[:, None]
        T_w_c = T_w_b @ self.cam0.T_b_c
        return p_c @ T_w_c[:3, :3].T + T_w_c[:3, 3]

    def reproject(self, p_w: np.ndarray, t_ns: int, cam: int = 0) -> np.ndarray | None:
        """World points -> pixels of cam at t; NaN where occluded (cam0 only, by depth map)."""
        T_w_b = self.poses.T_w_b(t_ns)
        if T_w_b is None:
            return None
        c = self.cam0 if cam == 0 else self.cam1
        T_c_w = np.linalg.inv(T_w_b @ c.T_b_c)
        p_c = p_w @ T_c_w[:3, :3].T + T_c_w[:3, 3]
        uv = c.project(p_c)
        inside = (uv[:, 0] >= 0) & (uv[:, 1] >= 0) & (uv[:, 0] <= c.width - 1) & (uv[:, 1] <= c.height - 1)
        uv[~inside] = np.nan
        if cam == 0:
            d = self.depth(t_ns)
            if d is not None:
                z_map = sample_depth_m(d, np.nan_to_num(uv, nan=-1.0))
                occluded = np.isfinite(z_map) & (np.abs(z_map - p_c[:, 2]) > 0.05 * p_c[:, 2])
                uv[occluded] = np.nan
        return uv


# ---------------------------------------------------------------- evaluation
@dataclass
class Report:
    frames: int = 0
    features_per_frame: list = field(default_factory=list)
    tracked_per_frame: list = field(default_factory=list)  # continued from the previous frame
    stage_ms: dict = field(default_factory=dict)  # thread CPU per front-end stage
    load: list = field(default_factory=list)  # 1-min load average, sampled
    step_err_xy: list = field(default_factory=list)  # frame-to-frame error (u, v), px
    step_weight: list = field(default_factory=list)
    step_fb: list = field(default_factory=list)
    step_evidence: list = field(default_factory=list)  # evidence rows of the step observations
    drift_err: list = field(default_factory=list)  # per observation: error vs truth from birth, px
    drift_weight: list = field(default_factory=list)
    track_drift: dict = field(default_factory=dict)  # id -> max error vs truth from birth, px
    track_life: dict = field(default_factory=dict)  # id -> frames
    stereo_err: list = field(default_factory=list)
    elapsed_ms: list = field(default_factory=list)
    cpu_ms: list = field(default_factory=list)
    warnings: int = 0
    keyframes: int = 0
    noise_sigma: list = field(default_factory=list)  # the front-end's estimate of the image noise, grey levels

    def step_error_px(self) -> np.ndarray:
        return np.linalg.norm(np.array(self.step_err_xy).reshape(-1, 2), axis=1)

    def summary(self) -> dict:
        err = self.step_error_px()
        drift = np.array(list(self.track_drift.values()))
        life = np.array(list(self.track_life.values()))
        fpf = np.array(self.features_per_frame)
        tpf = np.array(self.tracked_per_frame)
        multi = life[life >= 2] if len(life) else life
        s = dict(
            frames=self.frames,
            keyframes=self.keyframes,
            warnings=self.warnings,
            features_per_frame_mean=float(fpf.mean()) if len(fpf) else 0.0,
            features_per_frame_min=int(fpf[1:].min()) if len(fpf) > 1 else 0,
            observations_with_truth=int(len(err)),
            step_precision_1px=float((err < 1.0).mean()) if len(err) else float("nan"),
            step_error_median_px=float(np.median(err)) if len(err) else float("nan"),
            # Bias vs noise: the mean error vector, and per axis 1.4826 * MAD (sigma if Gaussian).
            step_error_mean_px=np.mean(self.step_err_xy, axis=0).tolist() if self.step_err_xy else [],
            step_error_robust_sigma_px=(
                1.4826 * np.median(np.abs(np.array(self.step_err_xy) - np.median(self.step_err_xy, axis=0)), axis=0)
            ).tolist()
            if self.step_err_xy
            else [],
            tracks_evaluated=int(len(drift)),
            track_precision_1px=float((drift < 1.0).mean()) if len(drift) else float("nan"),
            track_lifetime_mean_frames=float(life.mean()) if len(life) else 0.0,
            track_lifetime_median_frames=float(np.median(life)) if len(life) else 0.0,
            tracked_per_frame_mean=float(tpf[1:].mean()) if len(tpf) > 1 else 0.0,
            tracked_per_frame_min=int(tpf[1:].min()) if len(tpf) > 1 else 0,
            continued_track_lifetime_mean_frames=float(multi.mean()) if len(multi) else 0.0,
            continued_track_lifetime_median_frames=float(np.median(multi)) if len(multi) else 0.0,
            load_average_1min=float(np.mean(self.load)) if self.load else float("nan"),
            image_noise_sigma_median=float(np.median(self.noise_sigma)) if self.noise_sigma else float("nan"),
        )
        if len(err) > 2:
            s["spearman_weight_vs_error"] = float(spearmanr(self.step_weight, err).statistic)
            s["spearman_fb_vs_error"] = float(spearmanr(self.step_fb, err).statistic)
            ev = np.array(self.step_evidence)
            s["spearman_evidence_vs_error"] = {
                name: float(spearmanr(ev[:, k], err).statistic) if np.ptp(ev[:, k]) > 0 else float("nan")
                for k, name in enumerate(EVIDENCE_NAMES)
            }
        if len(self.drift_err) > 2:
            s["spearman_weight_vs_drift"] = float(spearmanr(self.drift_weight, self.drift_err).statistic)
        st = np.array(self.stereo_err)
        s["stereo_matches_with_truth"] = int(len(st))
        s["stereo_precision_1px"] = float((st < 1.0).mean()) if len(st) else float("nan")
        for name, v in (("elapsed_ms", self.elapsed_ms), ("cpu_ms", self.cpu_ms)):
            a = np.array(v[1:])  # the first frame only detects
            if len(a):
                s[f"{name}_median"] = float(np.median(a))
                s[f"{name}_p99"] = float(np.percentile(a, 99))
        s["stage_cpu_ms_median"] = {k: float(np.median(v[1:])) for k, v in self.stage_ms.items() if len(v) > 1}
        return s


def _record_frame(rep: Report, r: dict, i: int, birth: dict, prev: dict, t: int) -> None:
    """The frame's counters, timings and track bookkeeping."""
    rep.frames += 1
    rep.warnings += len(r["warnings"])
    rep.keyframes += bool(r["is_keyframe"])
    rep.elapsed_ms.append(r["stats"]["elapsed_ms"])
    rep.cpu_ms.append(r["stats"]["cpu_ms"])
    rep.noise_sigma.append(r["stats"]["noise_sigma"])
    for k in ("preprocess_ms", "klt_ms", "ransac_ms", "detect_ms", "stereo_ms", "evidence_ms"):
        rep.stage_ms.setdefault(k, []).append(r["stats"][k])
    if i % 20 == 0:
        rep.load.append(os.getloadavg()[0])
    ids, uv = r["track_ids"], r["uv0"].astype(np.float64)
    rep.features_per_frame.append(len(ids))
    rep.tracked_per_frame.append(int(sum(int(tid) in prev for tid in ids)))
    for j, tid in enumerate(ids):
        tid = int(tid)
        rep.track_life[tid] = rep.track_life.get(tid, 0) + 1
        if tid not in birth:
            birth[tid] = (t, uv[j].copy())


def _score_steps(rep: Report, truth: Truth, r: dict, prev: dict, prev_t: int | None, t: int) -> None:
    """Frame-to-frame truth for continued tracks."""
    ids, uv = r["track_ids"], r["uv0"].astype(np.float64)
    cont = [j for j, tid in enumerate(ids) if int(tid) in prev]
    if not cont or prev_t is None:
        return
    p_w = truth.lift(prev_t, np.array([prev[int(ids[j])] for j in cont]))
    uv_true = truth.reproject(p_w, t) if p_w is not None else None
    if uv_true is None:
        return
    e_xy = uv[cont] - uv_true
    ok = np.isfinite(e_xy).all(axis=1)
    rep.step_err_xy += e_xy[ok].tolist()
    rep.step_weight += r["weight"][cont][ok].tolist()
    rep.step_fb += r["evidence"][cont, 2][ok].tolist()
    rep.step_evidence += r["evidence"][cont][ok].tolist()


def _score_drift(rep: Report, truth: Truth, r: dict, birth: dict, t: int) -> None:
    """Drift from birth (the stricter measure: the error a landmark would see)."""
    ids, uv = r["track_ids"], r["uv0"].astype(np.float64)
    by_birth: dict[int, list[int]] = {}
    for j, tid in enumerate(ids):
        tb, _ = birth[int(tid)]
        if tb != t:
            by_birth.setdefault(tb, []).append(j)
    for tb, js in by_birth.items():
        p_w = truth.lift(tb, np.array([birth[int(ids[j])][1] for j in js]))
        uv_true = truth.reproject(p_w, t) if p_w is not None else None
        if uv_true is None:
            continue
        e = np.linalg.norm(uv[js] - uv_true, axis=1)
        for j, ej in zip(js, e):
            if np.isfinite(ej):
                rep.drift_err.append(float(ej))
                rep.drift_weight.append(float(r["weight"][j]))
                tid = int(ids[j])
                rep.track_drift[tid] = max(rep.track_drift.get(tid, 0.0), float(ej))


def _score_stereo(rep: Report, truth: Truth, r: dict, t: int) -> None:
    """Stereo: the right pixel of the same world point."""
    if truth.cam1 is None or not r["has_right"].any():
        return
    js = np.flatnonzero(r["has_right"])
    p_w = truth.lift(t, r["uv0"].astype(np.float64)[js])
    uv1_true = truth.reproject(p_w, t, cam=1) if p_w is not None else None
    if uv1_true is not None:
        e = np.linalg.norm(r["uv1"][js].astype(np.float64) - uv1_true, axis=1)
        rep.stereo_err += e[np.isfinite(e)].tolist()


def _dump_observations(rep: Report, dump: str) -> None:
    """Per-observation evidence, weight and true error (e.g. to fit the weight), written whole."""
    tmp = dump + ".tmp.npz"
    np.savez(
        tmp,
        evidence=np.array(rep.step_evidence, np.float32).reshape(-1, 8),
        weight=np.array(rep.step_weight, np.float32),
        error_px=rep.step_error_px().astype(np.float32),
    )
    os.replace(tmp, dump)


def evaluate(
    seq: Path, config: str = "", max_frames: int = 0, stereo: bool = True, dump: str | None = None, stereo_keyframes_only: bool = False
) -> dict:
    truth = Truth(seq)
    mav0 = seq / "mav0"
    left = rt.read_euroc_camera(str(mav0 / "cam0" / "sensor.yaml"), "cam0")
    right = rt.read_euroc_camera(str(mav0 / "cam1" / "sensor.yaml"), "cam1") if stereo else None
    t0, paths0, missing0 = rt.read_asl_images(str(mav0 / "cam0"))
    paths1: dict[int, str] = {}
    if stereo:
        t1, p1, _ = rt.read_asl_images(str(mav0 / "cam1"))
        paths1 = {int(t): p for t, p in zip(t1, p1)}
    rt.set_cv_threads(1)  # acceptance 4: single-threaded
    fe = rt.Frontend(left, right, config)
    rep = Report()
    birth: dict[int, tuple[int, np.ndarray]] = {}  # id -> (t_ns, uv) at birth
    prev: dict[int, np.ndarray] = {}
    prev_t = None
    n = len(t0) if max_frames <= 0 else min(max_frames, len(t0))
    for i in range(n):
        t = int(t0[i])
        img0 = cv2.imread(paths0[i], cv2.IMREAD_GRAYSCALE)
        if stereo:
            if t not in paths1:
                continue
            r = fe.process_stereo(t, img0, cv2.imread(paths1[t], cv2.IMREAD_GRAYSCALE), stereo_on_keyframes_only=stereo_keyframes_only)
        else:
            r = fe.process_mono(t, img0)
        _record_frame(rep, r, i, birth, prev, t)
        _score_steps(rep, truth, r, prev, prev_t, t)
        _score_drift(rep, truth, r, birth, t)
        if stereo:
            _score_stereo(rep, truth, r, t)
        prev = {int(tid): uv for tid, uv in zip(r["track_ids"], r["uv0"].astype(np.float64))}
        prev_t = t
    if dump:
        _dump_observations(rep, dump)
    s = rep.summary()
    s["sequence"] = str(seq)
    s["resolution"] = f"{left.width}x{left.height}"
    s["stereo"] = stereo
    s["missing_images"] = int(missing0)
    return s


def stereo_epipolar(seq: Path, config: str = "") -> dict:
    """Real stereo without ground truth (e.g. EuRoC): distance of every stereo match from the
    epipolar line of the calibration, computed here with OpenCV and numpy, right-camera px."""
    mav0 = seq / "mav0"
    c0, c1 = Cam.from_sensor_yaml(mav0 / "cam0" / "sensor.yaml"), Cam.from_sensor_yaml(mav0 / "cam1" / "sensor.yaml")
    T_c1_c0 = np.linalg.inv(c1.T_b_c) @ c0.T_b_c
    R, t = T_c1_c0[:3, :3], T_c1_c0[:3, 3]
    E = np.array([[0, -t[2], t[1]], [t[2], 0, -t[0]], [-t[1], t[0], 0]]) @ R
    fe = rt.Frontend(
        rt.read_euroc_camera(str(mav0 / "cam0" / "sensor.yaml")), rt.read_euroc_camera(str(mav0 / "cam1" / "sensor.yaml")), config
    )
    t0, p0, _ = rt.read_asl_images(str(mav0 / "cam0"))
    t1, p1, _ = rt.read_asl_images(str(mav0 / "cam1"))
    right = {int(a): b for a, b in zip(t1, p1)}
    errors, matches, features = [], [], []
    for t_ns, path in zip(t0, p0):
        if int(t_ns) not in right:
            continue
        r = fe.process_stereo(int(t_ns), cv2.imread(path, cv2.IMREAD_GRAYSCALE), cv2.imread(right[int(t_ns)], cv2.IMREAD_GRAYSCALE))
        m = r["has_right"]
        features.append(len(m))
        matches.append(int(m.sum()))
        if not m.any():
            continue
        h0 = np.c_[c0.normalised(r["uv0"][m]), np.ones(int(m.sum()))]
        h1 = np.c_[c1.normalised(r["uv1"][m]), np.ones(int(m.sum()))]
        lines = h0 @ E.T
        errors += (np.abs(np.sum(h1 * lines, axis=1)) / np.linalg.norm(lines[:, :2], axis=1) * c1.K[0, 0]).tolist()
    e = np.array(errors)
    return dict(
        sequence=str(seq),
        frames=len(features),
        features_per_frame_mean=float(np.mean(features)),
        stereo_matches_per_frame_mean=float(np.mean(matches)),
        epipolar_median_px=float(np.median(e)),
        epipolar_p95_px=float(np.percentile(e, 95)),
        epipolar_max_px=float(e.max()),
    )


def print_summary(s: dict) -> None:
    print(
        f"sequence {s['sequence']}  ({s['resolution']}, {'stereo' if s['stereo'] else 'mono'}, "
        f"{s['frames']} frames, {s['keyframes']} keyframes, {s['warnings']} warnings)"
    )
    print(f"  features per frame          mean {s['features_per_frame_mean']:.1f}  min {s['features_per_frame_min']}")
    print(
        f"  tracked per frame           mean {s['tracked_per_frame_mean']:.1f}  min {s['tracked_per_frame_min']}"
        f"  (continued from the previous frame; the rest are new)"
    )
    print(
        f"  track precision (<1 px)     {s['track_precision_1px']:.3f}  over {s['tracks_evaluated']} tracks "
        f"(max error vs truth propagated from birth)"
    )
    print(
        f"  step precision (<1 px)      {s['step_precision_1px']:.3f}  median step error "
        f"{s['step_error_median_px']:.3f} px  ({s['observations_with_truth']} observations)"
    )
    if s["step_error_mean_px"]:
        m, r = s["step_error_mean_px"], s["step_error_robust_sigma_px"]
        print(
            f"  step error (u, v)           mean ({m[0]:+.3f}, {m[1]:+.3f}) px, robust sigma ({r[0]:.3f}, {r[1]:.3f}) px  (bias vs noise)"
        )
    print(
        f"  track lifetime              mean {s['track_lifetime_mean_frames']:.1f}  median "
        f"{s['track_lifetime_median_frames']:.1f} frames;  tracks seen >= 2 frames: mean "
        f"{s['continued_track_lifetime_mean_frames']:.1f}  median {s['continued_track_lifetime_median_frames']:.1f}"
    )
    print(
        f"  image noise (left camera)   median {s['image_noise_sigma_median']:.2f} grey levels "
        f"(the front-end's estimate, Immerkaer's Laplacian: what limits KLT in weak texture)"
    )
    if "spearman_weight_vs_error" in s:
        print(
            f"  Spearman rho(weight, error) {s['spearman_weight_vs_error']:+.3f}   "
            f"(rho(e_fb, error) {s['spearman_fb_vs_error']:+.3f});  vs error from birth "
            f"{s.get('spearman_weight_vs_drift', float('nan')):+.3f}"
        )
        print("  rho(evidence, error)        " + "  ".join(f"{k} {v:+.2f}" for k, v in s["spearman_evidence_vs_error"].items()))
    if s["stereo"]:
        print(f"  stereo precision (<1 px)    {s['stereo_precision_1px']:.3f}  over {s['stereo_matches_with_truth']}")
    if "elapsed_ms_median" in s:
        print(
            f"  time per frame, 1 thread    wall median {s['elapsed_ms_median']:.2f} ms  p99 {s['elapsed_ms_p99']:.2f} ms"
            f";  thread CPU median {s['cpu_ms_median']:.2f} ms  p99 {s['cpu_ms_p99']:.2f} ms  (target < 8 ms)"
        )
        print(
            f"  machine load (1-min avg)    {s['load_average_1min']:.2f} on {os.cpu_count()} CPUs;  stage CPU medians: "
            + "  ".join(f"{k[:-3]} {v:.2f}" for k, v in s["stage_cpu_ms_median"].items())
        )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("sequence", nargs="?", help="ASL sequence folder (with mav0/) with ground truth and depth")
    ap.add_argument("--config", default="", help="front-end YAML (frontend: section); default: built-in")
    ap.add_argument("--mono", action="store_true", help="cam0 only")
    ap.add_argument("--max-frames", type=int, default=0)
    ap.add_argument("--synthetic", metavar="DIR", help="write a synthetic plane sequence to DIR and use it")
    ap.add_argument("--frames", type=int, default=60, help="synthetic: number of frames")
    ap.add_argument("--turbidity", type=float, default=0.0, help="synthetic: beta of (M7), 1/m")
    ap.add_argument("--noise", type=float, default=1.0, help="synthetic: sensor noise, grey levels")
    ap.add_argument("--particles", type=int, default=0, help="synthetic: marine-snow blobs per frame")
    ap.add_argument("--distortion", default="radtan", choices=["none", "radtan", "equidistant"])
    ap.add_argument(
        "--stereo-keyframes-only",
        action="store_true",
        help="match stereo on the front-end's keyframes only, as the pipeline does for the estimator's",
    )
    ap.add_argument("--json", help="also write the figures to this JSON file")
    ap.add_argument("--epipolar", action="store_true", help="real stereo without ground truth: only the epipolar error of the matches")
    ap.add_argument("--dump", help="write per-observation evidence, weight and true error to this .npz")
    a = ap.parse_args(argv)
    if a.synthetic:
        from bench.plane_sequence import PlaneSequenceSpec, write_plane_sequence

        seq = write_plane_sequence(
            a.synthetic,
            PlaneSequenceSpec(
                n_frames=a.frames, turbidity=a.turbidity, noise_sigma=a.noise, particles=a.particles, distortion_model=a.distortion
            ),
        )
    elif a.sequence:
        seq = Path(a.sequence)
    else:
        ap.error("give a SEQUENCE folder or --synthetic DIR")
    if a.epipolar:
        e = stereo_epipolar(Path(seq), a.config)
        print(
            f"sequence {e['sequence']}: {e['frames']} stereo pairs, features/frame {e['features_per_frame_mean']:.1f}, "
            f"stereo matches/frame {e['stereo_matches_per_frame_mean']:.1f}; epipolar error median "
            f"{e['epipolar_median_px']:.3f} px, p95 {e['epipolar_p95_px']:.3f} px, max {e['epipolar_max_px']:.3f} px"
        )
        return 0
    s = evaluate(Path(seq), a.config, a.max_frames, stereo=not a.mono, dump=a.dump, stereo_keyframes_only=a.stereo_keyframes_only)
    print_summary(s)
    if a.json:
        tmp = a.json + ".tmp"
        Path(tmp).write_text(json.dumps(s, indent=2))
        os.replace(tmp, a.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
