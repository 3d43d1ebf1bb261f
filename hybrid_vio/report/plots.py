"""The survey's top-view figure: the estimated path (aligned to the truth where there is one),
the truth, and the keyframes where the detector saw each species. Nothing here computes a metric."""

from __future__ import annotations

import os

import numpy as np

SPECIES_COLOURS = ("tab:orange", "tab:purple", "tab:cyan", "tab:olive", "tab:pink")
# one keyframe often shows several species: nested markers, the largest first, keep each visible
SPECIES_MARKERS = (("o", 11, "none"), ("s", 7, "none"), ("^", 4, None), ("D", 3, None), ("v", 3, None))


def plot_survey_top_view(
    p_est_w: np.ndarray, path: str | os.PathLike, title: str, p_gt_w: np.ndarray | None = None, marks: dict[str, np.ndarray] | None = None
) -> None:
    """``p_est_w`` [N, 3] the estimate (aligned when ``p_gt_w`` is given), ``marks``: species ->
    [K, 3] keyframe positions with a detection of it."""
    from hybrid_vio.eval.plots import _pyplot, _save

    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(9, 5.5))
    if p_gt_w is not None and len(p_gt_w):
        ax.plot(p_gt_w[:, 0], p_gt_w[:, 1], "k-", lw=1.6, label="ground truth")
    if len(p_est_w):
        ax.plot(
            p_est_w[:, 0],
            p_est_w[:, 1],
            "-",
            color="tab:red",
            lw=1.1,
            label="estimate" + (" (aligned to the truth)" if p_gt_w is not None else ""),
        )
        ax.plot(p_est_w[0, 0], p_est_w[0, 1], "o", color="tab:red", ms=6, label="start")
    for k, (species, p) in enumerate((marks or {}).items()):
        if len(p):
            marker, size, face = SPECIES_MARKERS[k % len(SPECIES_MARKERS)]
            colour = SPECIES_COLOURS[k % len(SPECIES_COLOURS)]
            ax.plot(
                p[:, 0],
                p[:, 1],
                marker,
                ms=size,
                ls="none",
                color=colour,
                mfc=face or colour,
                mew=1.2,
                label=f"keyframes with a {species} detection ({len(p)})",
            )
    ax.set_xlabel("x [m]"), ax.set_ylabel("y [m]"), ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3), ax.legend(loc="best", fontsize=8)
    ax.set_title(title, fontsize=10)
    fig.tight_layout()
    _save(fig, path)
