"""PNG figures of evaluations (matplotlib, Agg). Nothing here computes a metric."""

from __future__ import annotations

import os

import numpy as np

from hybrid_vio.eval.evaluate import TrajectoryEvaluation


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path: str | os.PathLike) -> None:
    """Atomically, with the umask's mode; a folder that cannot be written is an OutputError."""
    from hybrid_vio.io.atomic import atomic_path

    try:
        with atomic_path(path, suffix=".png") as tmp:
            fig.savefig(tmp, dpi=110, format="png")
    finally:
        _pyplot().close(fig)


def _t_rel_s(t_ns: np.ndarray, t0_ns: int) -> np.ndarray:
    return (t_ns - t0_ns).astype(np.float64) * 1e-9


def plot_traj_evaluation(ev: TrajectoryEvaluation, path: str | os.PathLike, title: str = "") -> None:
    """Top view (x-y) of truth and aligned estimate, and the ATE translation error over time."""
    plt = _pyplot()
    fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(12, 5))
    pr = ev.pair
    ax0.plot(pr.p_gt[:, 0], pr.p_gt[:, 1], "k-", lw=1.5, label="ground truth")
    ax0.plot(pr.p_est[:, 0], pr.p_est[:, 1], "-", color="tab:red", lw=1.0, label=f"estimate ({ev.alignment.mode})")
    ax0.plot(pr.p_gt[0, 0], pr.p_gt[0, 1], "ko", ms=5)
    ax0.set_xlabel("x [m]"), ax0.set_ylabel("y [m]"), ax0.set_aspect("equal", adjustable="datalim")
    ax0.set_title("top view (matched poses)"), ax0.legend(loc="best"), ax0.grid(alpha=0.3)
    t = _t_rel_s(ev.ate.t_ns, int(ev.ate.t_ns[0]))
    ax1.plot(t, ev.ate.trans_err_m, color="tab:blue", lw=1.0, label="ATE translation")
    ax1.axhline(ev.ate.trans.rmse, color="tab:blue", ls="--", lw=1, label=f"RMSE {ev.ate.trans.rmse:.4g} m")
    ax1.set_xlabel("time since first match [s]"), ax1.set_ylabel("error [m]"), ax1.grid(alpha=0.3)
    ax1.set_title("absolute translation error"), ax1.legend(loc="upper left")
    o = ev.options
    fig.suptitle(
        (title + "\n" if title else "") + f"align {o.align}, t_max_diff {o.t_max_diff_s} s, t_offset {o.t_offset_s} s, {len(pr)} matches",
        fontsize=10,
    )
    fig.tight_layout()
    _save(fig, path)


def plot_suite_top_view(sequence: str, evaluations: dict[str, TrajectoryEvaluation], path) -> None:
    """One sequence: the truth and the first good run of each method."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 6))
    first = next(iter(evaluations.values()))
    gt_drawn = False
    for k, (method, ev) in enumerate(evaluations.items()):
        if not gt_drawn or ev.gt_source != first.gt_source:
            ax.plot(ev.pair.p_gt[:, 0], ev.pair.p_gt[:, 1], "k-", lw=2.0, label="ground truth" if not gt_drawn else None)
            gt_drawn = True
        ax.plot(ev.pair.p_est[:, 0], ev.pair.p_est[:, 1], "-", lw=1.0, color=f"C{k}", label=f"{method} (ATE {ev.ate.trans.rmse:.3f} m)")
    ax.set_xlabel("x [m]"), ax.set_ylabel("y [m]"), ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3), ax.legend(loc="best", fontsize=8)
    ax.set_title(f"{sequence}: top view, first good run of each method, aligned ({first.options.align})", fontsize=10)
    fig.tight_layout()
    _save(fig, path)


def plot_suite_error_time(sequence: str, evaluations: dict[str, TrajectoryEvaluation], path) -> None:
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(8, 4.5))
    for k, (method, ev) in enumerate(evaluations.items()):
        t = _t_rel_s(ev.ate.t_ns, int(ev.ate.t_ns[0]))
        ax.plot(t, ev.ate.trans_err_m, lw=1.0, color=f"C{k}", label=method)
    ax.set_xlabel("time since first match [s]"), ax.set_ylabel("ATE translation [m]"), ax.grid(alpha=0.3)
    ax.legend(loc="upper left", fontsize=8)
    ax.set_title(f"{sequence}: absolute translation error over time")
    fig.tight_layout()
    _save(fig, path)


def plot_suite_box(ate_by_method_sequence: dict[str, dict[str, list[float]]], path, align: str) -> None:
    """Box plot of per-run ATE RMSE: one group per sequence, one box per method."""
    plt = _pyplot()
    methods = list(ate_by_method_sequence)
    sequences = sorted({s for m in methods for s in ate_by_method_sequence[m]})
    fig, ax = plt.subplots(figsize=(max(6, 1.6 * len(sequences) * max(1, len(methods)) / 2), 4.8))
    width = 0.8 / max(1, len(methods))
    for k, m in enumerate(methods):
        data = [ate_by_method_sequence[m].get(s, []) for s in sequences]
        pos = [i + (k - (len(methods) - 1) / 2) * width for i in range(len(sequences))]
        keep = [(p, d) for p, d in zip(pos, data) if d]
        if keep:
            bp = ax.boxplot([d for _, d in keep], positions=[p for p, _ in keep], widths=width * 0.8, patch_artist=True, manage_ticks=False)
            for b in bp["boxes"]:
                b.set_facecolor(f"C{k}"), b.set_alpha(0.6)
            for p, d in keep:  # the runs themselves: with few runs a box hides them
                ax.plot(np.full(len(d), p), d, "o", ms=3.5, color="k", alpha=0.7, zorder=3)
        ax.plot([], [], "s", color=f"C{k}", label=m)
    ax.set_xticks(range(len(sequences)), sequences, rotation=20)
    ax.set_ylabel(f"ATE RMSE [m] ({align}-aligned)"), ax.grid(alpha=0.3, axis="y"), ax.legend(fontsize=8)
    ax.set_title("ATE RMSE per run, across methods")
    fig.tight_layout()
    _save(fig, path)
