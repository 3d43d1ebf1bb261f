"""Ground truth a reconstruction is scored against: the true radiance of any frame.

``true_radiance_images(world, t_s)`` renders the frame at time ``t_s`` (s from the start, as
``render_frame``) as the camera would see it in clear water under the same light (see
``Renderer.render(..., true_radiance=True)``), through the same exposure, gain, vignetting and
gamma as the recorded frame but with no sensor noise, marine snow or motion blur: a view to
compare a radiance-corrected render with pixel by pixel. ``write_true_radiance`` writes such
PNGs for chosen frames of a simulated sequence beside its camera folders.

The specimens' true dimensions are in the sequence's ``animals.json`` (``size_m``: length,
width, height along the animal's x, y, z, the extent of its silhouette and relief).
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from hybrid_vio.errors import InputError
from hybrid_vio.sim.kernels import native as _native
from hybrid_vio.sim.kinematics import sensor_poses


def true_radiance_images(world, t_s: float, linear: bool = False) -> list[np.ndarray]:
    """Per camera: uint8 BGR [H, W, 3] (grey [H, W] on a mono rig) of the true radiance at
    ``t_s``; ``linear=True`` gives the float32 linear radiance [3, H, W] instead."""
    r = world.renderer
    if r is None:
        raise InputError("true radiance needs a world built with render=True")
    T_w_b = world.traj.matrices(np.array([t_s]))
    T_w_cs = [sensor_poses(T_w_b, world.kin.T_b(link))[0] for link in world.kin.camera_links]
    outs = r.render(T_w_cs, true_radiance=True)
    if linear:
        return [o.radiance for o in outs]
    cfg = world.scene.render
    colour = world.scene.rig.colour
    images = []
    for cs, o in zip(r.cams, outs):
        zero = np.zeros((3 if colour else 1, *o.radiance.shape[1:]), dtype=np.float32)
        images.append(
            _native.expose(
                radiance=o.radiance,
                vignette=cs.vignette,
                noise=zero,
                gain=cfg.gain,
                shot_noise=0.0,
                read_noise=0.0,
                gamma=cfg.gamma,
                colour=colour,
            )
        )
    return images


def write_true_radiance(world, seq_dir: str | Path, t0_ns: int, offsets_ns: np.ndarray, frame_indices: list[int]) -> list[Path]:
    """``<seq>/mav0/cam<k>/true_radiance/<stamp_ns>.png`` for the chosen frame indices (the
    stamps of the recorded frames: ``t0_ns + offsets_ns[i]``). Returns the paths written."""
    written = []
    for i in frame_indices:
        if not 0 <= i < len(offsets_ns):
            raise InputError(f"true radiance frame {i} outside the sequence's {len(offsets_ns)} frames")
        stamp = int(t0_ns + offsets_ns[i])
        for k, img in enumerate(true_radiance_images(world, float(offsets_ns[i]) * 1e-9)):
            d = Path(seq_dir) / "mav0" / f"cam{k}" / "true_radiance"
            d.mkdir(parents=True, exist_ok=True)
            p = d / f"{stamp}.png"
            if not cv2.imwrite(str(p), img):
                raise OSError(f"could not write {p}")
            written.append(p)
    return written
