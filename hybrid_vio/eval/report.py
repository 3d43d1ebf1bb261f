"""Text, JSON, Markdown and CSV reports of evaluations; every one starts with the header that
says how the numbers were computed (alignment, association, units)."""

from __future__ import annotations

import csv
import io
import json
import math

import numpy as np

from hybrid_vio.eval.evaluate import RpeDelta, TrajectoryEvaluation, header_dict, header_lines
from hybrid_vio.eval.suite import SuiteResult
from hybrid_vio.io.atomic import write_text_atomic  # noqa: F401 (re-exported)


def _json_clean(x):
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, dict):
        return {k: _json_clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_json_clean(v) for v in x]
    return x


def to_json(obj) -> str:
    return json.dumps(_json_clean(obj), indent=2) + "\n"


def traj_text(ev: TrajectoryEvaluation) -> str:
    o = ev.options
    out = [
        "# hvio eval traj",
        *[f"# {h}" for h in header_lines(o)],
        f"ground truth: {ev.gt_source} ({ev.n_gt} poses)",
        f"estimate:     {ev.est_source} ({ev.n_est} poses)",
        f"matched poses: {len(ev.pair)}   ground-truth path over the matches: {ev.gt_path_length_m:.3f} m",
    ]
    al = ev.alignment
    if al.mode != "none":
        out.append(
            f"alignment {al.mode}: scale {al.s:.6f}, yaw {np.degrees(al.yaw_rad):.3f} deg, "
            f"translation [{al.t[0]:.4f}, {al.t[1]:.4f}, {al.t[2]:.4f}] m"
        )

    def stats_line(name, st, unit, scale=1.0):
        return (
            f"{name:<24} rmse {st.rmse * scale:.6f}  mean {st.mean * scale:.6f}  median {st.median * scale:.6f}  "
            f"std {st.std * scale:.6f}  min {st.min * scale:.6f}  max {st.max * scale:.6f} {unit}  (n {st.count})"
        )

    out.append(stats_line("ATE translation", ev.ate.trans, "m"))
    out.append(stats_line("ATE rotation", ev.ate.rot, "deg", 180 / np.pi))
    out.append(f"{'ATE rmse / path length':<24} {ev.ate_percent_of_path:.3f} %")
    for r in ev.rpe:
        label = RpeDelta(r.delta, r.delta_unit).label()
        out.append(stats_line(f"RPE {label} translation", r.trans, "m"))
        out.append(stats_line(f"RPE {label} rotation", r.rot, "deg", 180 / np.pi))
    out += [f"skipped RPE {s}" for s in ev.rpe_skipped]
    out += [f"warning: {w}" for w in ev.warnings]
    return "\n".join(out) + "\n"


# ---- suite -----------------------------------------------------------------------------------

SUITE_COLUMNS = (
    "method",
    "sequence",
    "runs",
    "failed",
    "ate_rmse_m_mean",
    "ate_rmse_m_std",
    "ate_rmse_m_runs",
    "ate_rot_rmse_deg_mean",
    "rpe_label",
    "rpe_trans_rmse_m_mean",
    "rpe_rot_rmse_deg_mean",
    "gt_path_length_m",
    "ate_percent_of_path",
    "rate_hz",
    "frame_ms",
    "failures",
)


def _mean(v):
    return float(np.mean(v)) if len(v) else math.nan


def suite_rows(res: SuiteResult) -> list[dict]:
    rows = []
    d0 = res.options.rpe_deltas[0] if res.options.rpe_deltas else None
    first_delta = d0.label() if d0 else ""

    def first_rpe(ev):  # the table's RPE column is the first requested delta (None where it was skipped)
        return next((r for r in ev.rpe if d0 and (r.delta, r.delta_unit) == (float(d0.value), d0.unit)), None)

    for m in res.methods():
        for s in res.sequences():
            cell = res.cell(m, s)
            if not cell:
                continue
            ok = [r for r in cell if r.evaluation is not None]
            ate = [r.evaluation.ate.trans.rmse for r in ok]
            rpes = [x for x in (first_rpe(r.evaluation) for r in ok) if x is not None]
            rpe_t = [x.trans.rmse for x in rpes]
            rpe_r = [float(np.degrees(x.rot.rmse)) for x in rpes]
            path = _mean([r.evaluation.gt_path_length_m for r in ok])
            rates = [r.rate_hz for r in cell if math.isfinite(r.rate_hz)]
            ms = [r.frame_ms for r in cell if math.isfinite(r.frame_ms)]
            rows.append(
                {
                    "method": m,
                    "sequence": s,
                    "runs": len(cell),
                    "failed": len(cell) - len(ok),
                    "ate_rmse_m_mean": _mean(ate),
                    "ate_rmse_m_std": float(np.std(ate)) if ate else math.nan,
                    "ate_rmse_m_runs": ate,
                    "ate_rot_rmse_deg_mean": _mean([np.degrees(r.evaluation.ate.rot.rmse) for r in ok]),
                    "rpe_label": first_delta if rpe_t else "",
                    "rpe_trans_rmse_m_mean": _mean(rpe_t),
                    "rpe_rot_rmse_deg_mean": _mean(rpe_r),
                    "gt_path_length_m": path,
                    "ate_percent_of_path": 100.0 * _mean(ate) / path if ate and path > 0 else math.nan,
                    "rate_hz": _mean(rates),
                    "frame_ms": _mean(ms),
                    "failures": [f"{r.run.run}: {r.failure}" for r in cell if r.failure],
                }
            )
    return rows


def _fmt(x, nd=4):
    if isinstance(x, float):
        return "—" if not math.isfinite(x) else f"{x:.{nd}f}"
    return str(x)


def suite_markdown(res: SuiteResult, rows: list[dict]) -> str:
    o = res.options
    out = ["# Trajectory evaluation suite", "", f"Runs: `{res.root}`; ground truth: `{res.gt_root}`.", ""]
    out += [f"- {h}" for h in header_lines(o)]
    out += ["- ATE RMSE is the mean over the successful runs of each cell; a run that failed counts in 'failed' and not in the mean.", ""]
    methods, seqs = res.methods(), res.sequences()
    out += ["## ATE RMSE [m] (mean over runs)", "", "| sequence | " + " | ".join(methods) + " |", "|---|" + "---|" * len(methods)]
    by = {(r["method"], r["sequence"]): r for r in rows}
    for s in seqs:
        cells = []
        for m in methods:
            r = by.get((m, s))
            if r is None:
                cells.append("")
                continue
            txt = _fmt(r["ate_rmse_m_mean"]) if r["runs"] > r["failed"] else "FAILED"
            if r["failed"] and r["runs"] > r["failed"]:
                txt += f" ({r['failed']}/{r['runs']} failed)"
            elif r["failed"]:
                txt += f" ({r['failed']}/{r['runs']})"
            cells.append(txt)
        out.append(f"| {s} | " + " | ".join(cells) + " |")
    out += [
        "",
        "## Details",
        "",
        "| method | sequence | runs | failed | ATE RMSE [m] mean ± std | ATE rot [deg] | "
        f"RPE {rows[0]['rpe_label'] if rows else ''} trans [m] | RPE rot [deg] | path [m] | ATE % of path | rate [Hz] |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        out.append(
            f"| {r['method']} | {r['sequence']} | {r['runs']} | {r['failed']} | "
            f"{_fmt(r['ate_rmse_m_mean'])} ± {_fmt(r['ate_rmse_m_std'])} | {_fmt(r['ate_rot_rmse_deg_mean'], 3)} | "
            f"{_fmt(r['rpe_trans_rmse_m_mean'])} | {_fmt(r['rpe_rot_rmse_deg_mean'], 3)} | "
            f"{_fmt(r['gt_path_length_m'], 2)} | {_fmt(r['ate_percent_of_path'], 2)} | {_fmt(r['rate_hz'], 1)} |"
        )
    fails = [(r["method"], r["sequence"], f) for r in rows for f in r["failures"]]
    if fails:
        out += ["", "## Failures", ""] + [f"- {m} / {s} / {f}" for m, s, f in fails]
    return "\n".join(out) + "\n"


def suite_csv(res: SuiteResult, rows: list[dict]) -> str:
    buf = io.StringIO()
    for h in header_lines(res.options):
        buf.write(f"# {h}\n")
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(SUITE_COLUMNS)
    for r in rows:
        vals = []
        for c in SUITE_COLUMNS:
            v = r[c]
            if isinstance(v, list):
                v = ";".join(f"{x:.6f}" if isinstance(x, float) else str(x) for x in v)
            elif isinstance(v, float):
                v = "" if not math.isfinite(v) else f"{v:.6f}"
            vals.append(v)
        w.writerow(vals)
    return buf.getvalue()


def suite_json(res: SuiteResult, rows: list[dict]) -> str:
    runs = [
        {
            "method": r.run.method,
            "sequence": r.run.sequence,
            "run": r.run.run,
            "path": str(r.run.path),
            "failure": r.failure,
            "rate_hz": r.rate_hz,
            "frame_ms": r.frame_ms,
            "evaluation": r.evaluation.summary() if r.evaluation else None,
        }
        for r in res.runs
    ]
    return to_json(
        {
            "header": header_dict(res.options),
            "root": str(res.root),
            "gt_root": str(res.gt_root),
            "ground_truth": res.gt_paths,
            "table": rows,
            "runs": runs,
        }
    )
