"""`hvio reconstruct`: views of one specimen -> trained Gaussians -> PLY, morphometrics,
held-out renders and metrics."""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from hybrid_vio.errors import InputError
from hybrid_vio.medium.lamps import LampRig, lamp_irradiance, lamp_rigs
from hybrid_vio.medium.model import ChannelFit
from hybrid_vio.reconstruct.views import CropView, SpecimenBox, animal_box, crop_rect, make_view, undistort_maps


@dataclass
class ViewSet:
    train: list[CropView]
    heldout: list[CropView]
    box: SpecimenBox
    animal: dict | None
    scene: str
    lamps: list[LampRig]  # per camera (empty: the scene has no lamps)
    cam_of: dict[str, int]  # view name -> camera index
    true_dims: dict | None = None  # the simulator's shape of the animal (reconstruct.truth)
    poses: str = ""  # where the poses came from


def _world(seq_dir: Path):
    from hybrid_vio.sim.config import load_scene
    from hybrid_vio.sim.simulate import build_world, scaled_scene

    sim = json.loads((seq_dir / "sim.json").read_text())
    scene = load_scene(sim["scene"])
    from hybrid_vio.io.asl import AslSequence

    seq = AslSequence(seq_dir)
    scale = seq.rig.cameras[0].width / scene.rig.cameras[0].width
    scene = scaled_scene(scene, round(scale, 6))
    return seq, scene, build_world(scene, int(sim["seed"]), float(sim["duration_s"]))


def _pose_source(seq_dir: Path, seq, world, scene, animal_id: int, run_dir: Path | None):
    """(box, T_w_c(k, t_ns) or None, true animal id or None, a note on the poses): the
    simulator's truth, or the run's estimate with the census's box (reconstruct.poses)."""
    if run_dir is None:
        box, _ = animal_box(seq_dir, animal_id)
        links = world.kin.camera_links

        def truth_pose(k: int, t_ns: int) -> np.ndarray:
            return world.traj.matrices(np.array([(t_ns - scene.t0_ns) * 1e-9]))[0] @ world.kin.T_b(links[k])

        return box, truth_pose, animal_id, "ground truth of the simulated sequence"
    from hybrid_vio.reconstruct.poses import RunPoses, census_box, census_row, match_true_animal, run_trajectory

    traj, name = run_trajectory(run_dir)
    row = census_row(run_dir, animal_id)
    poses = RunPoses(traj)
    T_b_cs = [c.T_b_c for c in seq.rig.cameras]  # the rig's calibration

    def run_pose(k: int, t_ns: int) -> np.ndarray | None:
        T = poses.T_w_b(t_ns)
        return None if T is None else T @ T_b_cs[k]

    true_id, dist = match_true_animal(run_dir, name, seq_dir, row) if (seq_dir / "animals.json").is_file() else (None, None)
    note = f"{run_dir / name}; box of census animal {animal_id} ({row['species']}, {row['length_m']:.3f} m)"
    if true_id is not None:
        note += f", the true animal {true_id} {dist * 100:.1f} cm from it after alignment"
    return census_box(row), run_pose, true_id, note


def collect_views(
    seq_dir: Path,
    animal_id: int,
    medium: list[ChannelFit] | None,
    max_views: int = 24,
    holdout_every: int = 4,
    min_px: int = 40,
    truth_for_all: bool = False,
    run_dir: Path | None = None,
    log=print,
) -> ViewSet:
    """Keyframes of both cameras that see the whole box (>= ``min_px`` wide), evenly thinned to
    ``max_views``; every ``holdout_every``-th is held out (with its true radiance;
    ``truth_for_all``: every view gets it, for the oracle-target check). ``run_dir``: poses
    and box from that run, ``animal_id`` is then the census's id (animals.csv)."""
    from hybrid_vio.medium.samples import _read_png
    from hybrid_vio.reconstruct.truth import true_dimensions
    from hybrid_vio.sim.camera import pixel_rays
    from hybrid_vio.sim.sensor import vignette
    from hybrid_vio.sim.truth import true_radiance_images

    seq, scene, world = _world(seq_dir)
    box, pose, true_id, note = _pose_source(seq_dir, seq, world, scene, animal_id, run_dir)
    animal = (
        next(a for a in json.loads((seq_dir / "animals.json").read_text())["animals"] if a["id"] == true_id)
        if true_id is not None
        else None
    )
    rigs = lamp_rigs(world) if world.kin.light_links and scene.lights.intensity > 0 else []
    cands = []
    for k, cam in enumerate(seq.rig.cameras):
        for t_ns, path in seq.camera_index(k):
            T_w_c = pose(k, t_ns)
            rect = None if T_w_c is None else crop_rect(box, cam, T_w_c)
            if rect is not None and min(rect[2], rect[3]) >= min_px:
                cands.append((k, t_ns, path, T_w_c, rect))
    if len(cands) < 4:
        raise InputError(f"{seq_dir}: animal {animal_id} is wholly in view (>= {min_px} px) in {len(cands)} frames, need >= 4")
    picks = [cands[i] for i in np.unique(np.linspace(0, len(cands) - 1, min(max_views, len(cands))).round().astype(int))]
    maps = [undistort_maps(c) for c in seq.rig.cameras]
    vigs = [vignette(c, np.linalg.norm(pixel_rays(c), axis=-1).reshape(-1), scene.render.vignetting) for c in seq.rig.cameras]
    train, held = [], []
    for j, (k, t_ns, path, T_w_c, rect) in enumerate(picks):
        raw = _read_png(path).astype(np.float64) / 255.0
        lin = raw**scene.render.gamma / (scene.render.gain * vigs[k][..., None])
        z = seq.depth(k, t_ns)
        if z is None:  # the points inside the box come from the depth maps
            raise InputError(f"{seq_dir}: no depth map of cam{k} at {t_ns} (simulate without --no-depth)")
        is_held = j % holdout_every == holdout_every // 2
        truth = None
        if is_held or truth_for_all:  # the simulator's true radiance J of this frame (M7)
            truth = true_radiance_images(world, (t_ns - scene.t0_ns) * 1e-9, linear=True)[k].transpose(1, 2, 0)
        v = make_view(f"cam{k}_{t_ns}", seq.rig.cameras[k], T_w_c, rect, lin, z, truth, maps[k], medium, rigs[k] if rigs else None)
        (held if is_held else train).append(v)
    log(f"{len(train)} training and {len(held)} held-out views of animal {animal_id} (poses: {note})")
    dims = true_dimensions(world, true_id) if true_id is not None else None
    return ViewSet(train, held, box, animal, scene.name, rigs, {f"cam{k}_{t}": k for k, t, *_ in picks}, dims, note)


def lamp_fn(vs: ViewSet, v: CropView, beta_per_m):
    """The lamps' irradiance at Gaussians seen from ``v`` (None without lamps)."""
    if not vs.lamps:
        return None
    rig = vs.lamps[vs.cam_of[v.name]]
    R_cw, t_cw = v.cam.R_cw, v.cam.t_cw

    def fn(means_w: np.ndarray, normals_w: np.ndarray) -> np.ndarray:
        return lamp_irradiance(rig, means_w @ R_cw.T + t_cw, normals_w @ R_cw.T, beta_per_m)

    return fn


def init_from_views(views: list[CropView], box: SpecimenBox, n_max: int, rng, fns=None) -> dict:
    """Back-projected pixels of the training crops inside the (padded) box: positions, the
    corrected colours, radii (the pixel footprint at that distance), normals and (``fns``: the
    views' lamp functions) the lamps' irradiance there."""
    rows = {"P": [], "C": [], "R": [], "N": [], "E": []}
    for j, v in enumerate(views):
        ok = np.isfinite(v.points_w).all(1) & np.isfinite(v.normals_w).all(1)
        ok &= box.contains(np.nan_to_num(v.points_w), pad=1.3)
        rows["P"].append(v.points_w[ok])
        rows["C"].append(v.corrected.reshape(-1, 3)[ok])
        rows["R"].append((v.dist_m.reshape(-1)[ok] / v.cam.fx) * 1.5)
        rows["N"].append(v.normals_w[ok])
        if fns is not None and fns[j] is not None:
            rows["E"].append(fns[j](v.points_w[ok], v.normals_w[ok]))
    out = {k: np.concatenate(r) for k, r in rows.items() if r}
    if len(out["P"]) < 50:
        raise InputError(f"{len(out['P'])} depth points inside the box, need >= 50")
    sel = rng.choice(len(out["P"]), min(n_max, len(out["P"])), replace=False)
    return {k: r[sel] for k, r in out.items()}


def psnr_ssim(render: np.ndarray, target: np.ndarray) -> tuple[float, float]:
    """On the 8-bit PNGs as written (gamma-encoded, the same white point)."""
    import torch

    from hybrid_vio.splat.loss import ssim_map

    a, b = render.astype(np.float64) / 255, target.astype(np.float64) / 255
    mse = float(np.mean((a - b) ** 2))
    ta = torch.from_numpy(a).permute(2, 0, 1)[None]
    tb = torch.from_numpy(b).permute(2, 0, 1)[None]
    return (10 * np.log10(1 / max(mse, 1e-12)), float(ssim_map(ta, tb).mean()))


def to_png(lin: np.ndarray, white: float) -> np.ndarray:
    return (np.clip(lin / white, 0, 1) ** (1 / 2.2) * 255 + 0.5).astype(np.uint8)


def write_png(path: Path, rgb8: np.ndarray) -> None:
    from hybrid_vio.io.atomic import write_bytes_atomic

    ok, buf = cv2.imencode(".png", rgb8[..., ::-1])
    write_bytes_atomic(path, buf.tobytes())


def now() -> float:
    return time.perf_counter()


def view_mask(v: CropView, box: SpecimenBox, pad: float = 1.3) -> np.ndarray:
    """Pixels whose depth point lies in the padded box: the specimen and the floor around it
    (what the Gaussians are initialised on and judged on)."""
    ok = np.isfinite(v.points_w).all(1) & box.contains(np.nan_to_num(v.points_w), pad=pad)
    return ok.reshape(v.dist_m.shape)


def evaluate(p: dict, vs: ViewSet, out: Path, beta_per_m) -> list[dict]:
    """Held-out renders beside the true radiance (PNGs), PSNR/SSIM from those PNGs over the mask."""
    from hybrid_vio.splat import native
    from hybrid_vio.splat.train import View, view_colours

    (out / "heldout").mkdir(parents=True, exist_ok=True)
    rows = []
    for v in vs.heldout:
        colours, _ = view_colours(p, View(v.name, v.cam, v.truth, None, lamp_fn(vs, v, beta_per_m)))
        img, _ = native.render({**p, "colours": colours}, v.cam)
        m = view_mask(v, vs.box)
        white = float(np.percentile(v.truth[m], 99.5))
        r8, t8 = to_png(img, white), to_png(v.truth, white)
        r8[~m], t8[~m] = 0, 0
        write_png(out / "heldout" / f"{v.name}_render.png", r8)
        write_png(out / "heldout" / f"{v.name}_target.png", t8)
        write_png(out / "heldout" / f"{v.name}_input.png", np.where(m[..., None], to_png(v.observed_lin, white), 0))
        a = r8[m].astype(np.float64) / 255
        b = t8[m].astype(np.float64) / 255
        psnr = 10 * np.log10(1 / max(float(np.mean((a - b) ** 2)), 1e-12))
        _, ssim = psnr_ssim(r8, t8)
        rows.append({"view": v.name, "psnr_db": float(psnr), "ssim_crop": ssim, "mask_px": int(m.sum())})
    return rows


def _truth_table(t: dict) -> dict:
    """The measures' true values: size_m's axes and its ellipsoid's volume (what length_m ..
    volume_m3 estimate), the surface's top and volume above the floor (the visible ones)."""
    s = t["size_m"]
    return {
        "length_m": s["length"],
        "width_m": s["width"],
        "height_m": s["height"],
        "volume_m3": np.pi / 6 * s["length"] * s["width"] * s["height"],
        "visible_height_m": t["height_m"],
        "visible_volume_m3": t["volume_m3"],
    }


def reconstruct(
    seq_dir: Path,
    animal_id: int,
    medium: list[ChannelFit] | None,
    out: Path,
    cfg,
    n_init: int = 3000,
    max_views: int = 24,
    oracle_target: bool = False,
    lamp_shading: bool = True,
    run_dir: Path | None = None,
    log=print,
) -> dict:
    """``oracle_target``: train on the true radiance itself (an upper bound of what the
    Gaussians can do, separate from the medium's correction; evaluation only).
    ``lamp_shading``: the Gaussians' colour has a part lit by the vehicle's lamps (known from
    the rig's calibration), predicted per view; False: one colour per Gaussian."""
    from hybrid_vio.reconstruct.morpho import measure
    from hybrid_vio.reconstruct.ply import write_gaussian_ply, write_point_cloud_ply
    from hybrid_vio.splat.train import View, fit, init_gaussians

    t_start = now()
    vs = collect_views(seq_dir, animal_id, medium, max_views=max_views, truth_for_all=oracle_target, run_dir=run_dir, log=log)
    if oracle_target:
        for v in vs.train:
            v.corrected = v.truth
    rng = np.random.default_rng(cfg.seed)
    # the lamp-to-surface leg's attenuation: the medium's beta (none known: clear water)
    beta = [f.beta_per_m for f in medium] if medium is not None else [0.0, 0.0, 0.0]
    if not lamp_shading:
        vs.lamps = []
    fns = [lamp_fn(vs, v, beta) for v in vs.train]
    init = init_from_views(vs.train, vs.box, n_init, rng, fns)
    p = init_gaussians(init["P"], init["C"], init["R"], init["N"], init.get("E"))
    views = [View(v.name, v.cam, v.corrected, view_mask(v, vs.box), f) for v, f in zip(vs.train, fns)]
    extent = float(2 * np.linalg.norm(vs.box.half_m))
    p, stats = fit(p, views, extent, cfg, log)
    out.mkdir(parents=True, exist_ok=True)
    rows = evaluate(p, vs, out, beta)
    if "lamp_colours" in p:  # the files carry the colour under the lamps' median irradiance at init
        p = {**p, "colours": p["colours"] + p["lamp_colours"] * np.median(init["E"], axis=0)}
    write_gaussian_ply(out / "specimen.ply", p)
    op = 1 / (1 + np.exp(-p["opacity_logits"]))
    solid = (op > 0.2) & vs.box.contains(p["means"])  # a CPU budget leaves most splats translucent
    write_point_cloud_ply(out / "points.ply", p["means"][solid], p["colours"][solid])
    try:
        morph = measure(p, vs.box)
    except InputError as exc:  # the other outputs stay useful: say why there are no measures
        morph = {"error": str(exc)}
    if vs.true_dims is not None and "error" not in morph:  # evaluation against the simulator's animal
        morph["truth"] = truth = _truth_table(vs.true_dims)
        morph["rel_error"] = {k: morph[k] / truth[k] - 1 for k in truth if k in morph}
    (out / "morphometrics.json").write_text(json.dumps(morph, indent=1) + "\n")
    metrics = {
        "animal": animal_id,
        "class": vs.animal["class"] if vs.animal else None,
        "scene": vs.scene,
        "corrected": medium is not None,
        "lamp_shading": bool(vs.lamps),
        "train_views": len(vs.train),
        "heldout_views": len(vs.heldout),
        "heldout": rows,
        "psnr_db_mean": float(np.mean([r["psnr_db"] for r in rows])),
        "ssim_mean": float(np.mean([r["ssim_crop"] for r in rows])),
        **stats,
        "total_s": now() - t_start,
        "poses": vs.poses,
        "true_animal": None if vs.animal is None else vs.animal["id"],
    }
    (out / "metrics.json").write_text(json.dumps(metrics, indent=1) + "\n")
    return metrics
