"""``hvio eval``: trajectory errors with evo's conventions (``traj``), suites of runs (``suite``).

Other evaluation commands plug in without editing this file: a module
``hybrid_vio/cli/eval_<name>.py`` with ``register_eval(subparsers)`` is found by name.
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys
from pathlib import Path

from hybrid_vio.cli.args import finite_float, float_in, int_in, path_arg, refuse_own_input

ORDER = 60
SUITE_MARKER = "suite.json"  # marks a folder as an earlier suite output (replaced without --overwrite)

ALIGN_HELP = (
    "alignment of the estimate before measuring: se3 (default; Umeyama rotation+translation, as "
    "published EuRoC tables), sim3 (with scale, monocular), posyaw (translation + yaw, the 4 DoF "
    "VIO cannot observe), none"
)
GT_RULE = """\
ground truth of sequence S under --gt-root: the first that exists of
  S/      an ASL folder (S/mav0/state_groundtruth_estimate0/data.csv)
  S.tum   TUM file (seconds)       S.txt   TUM file       S.csv   EuRoC ground-truth CSV
A run is FAILED (listed, not fatal) when its run.json says "status": "failed" (or "failed": true,
"ok": false), when trajectory.tum is missing or empty, or when it cannot be scored (no matching
stamps, too few poses). timing.csv (t_ns, ..., total_ms) gives the processing rate."""


def _rpe_delta(text: str):
    from hybrid_vio.errors import InputError
    from hybrid_vio.eval.evaluate import RpeDelta

    try:
        return RpeDelta.parse(text)
    except InputError as exc:  # argparse names the flag itself: "argument --rpe: 'ten': expected ..."
        raise argparse.ArgumentTypeError(str(exc).removeprefix("--rpe ")) from None


def _add_metric_options(p: argparse.ArgumentParser) -> None:
    from hybrid_vio.eval.alignment import ALIGN_MODES
    from hybrid_vio.eval.association import DEFAULT_T_MAX_DIFF_S
    from hybrid_vio.eval.evaluate import DEFAULT_ALIGN

    p.add_argument("--align", choices=ALIGN_MODES, default=DEFAULT_ALIGN, help=ALIGN_HELP)
    p.add_argument("--align-first", type=int_in(1), metavar="N", help="align on the first N matched poses only")
    p.add_argument(
        "--t-max-diff",
        type=float_in(0.0),
        default=DEFAULT_T_MAX_DIFF_S,
        metavar="S",
        help=f"largest stamp difference of a matched pair, s (default {DEFAULT_T_MAX_DIFF_S}, as evo)",
    )
    p.add_argument(
        "--t-offset", type=finite_float, default=0.0, metavar="S", help="added to the estimate's stamps before matching, s (default 0)"
    )
    p.add_argument(
        "--rpe",
        action="append",
        metavar="DELTA",
        type=_rpe_delta,
        help="RPE pair spacing: '10f' (frames) or '1m' (metres of path); repeatable "
        "(default: 1f and 1m; a default that finds no pair is skipped)",
    )
    p.add_argument(
        "--rpe-pairs-from", choices=("est", "gt"), default="est", help="whose travelled path picks the distance pairs (default est, as evo)"
    )


def register(sub) -> None:
    p = sub.add_parser(
        "eval",
        help="trajectory error (ATE/RPE, evo conventions) and suites of runs",
        description="Evaluate estimates against ground truth. Numbers follow evo's definitions (docs/evaluation.md).",
    )
    kinds = p.add_subparsers(dest="eval_kind", metavar="WHAT")
    kinds.required = True

    t = kinds.add_parser(
        "traj",
        help="ATE and RPE of one estimate against one ground truth",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="ATE and RPE of one estimate against a ground truth.",
        epilog="formats: tum (t[s] tx ty tz qx qy qz qw), euroc (ASL data.csv, or the ASL "
        "sequence folder), aqualoc (COLMAP img_number ... + image csv), kitti "
        "(3x4 poses + times file); auto guesses from name and columns.",
    )
    t.add_argument("--est", required=True, type=path_arg, help="estimated trajectory (file)")
    t.add_argument("--gt", required=True, type=path_arg, help="ground-truth trajectory: a file or an ASL sequence folder")
    from hybrid_vio.io.trajectory_formats import FORMATS

    for who in ("est", "gt"):
        t.add_argument(f"--{who}-format", choices=FORMATS, default="auto", help=f"format of --{who} (default auto)")
        t.add_argument(f"--{who}-times", help=f"KITTI times file for --{who}")
        t.add_argument(f"--{who}-images", help=f"AQUALOC image csv (t_ns,filename) for --{who}")
    _add_metric_options(t)
    t.add_argument("--json", metavar="OUT", type=path_arg, help="write the numbers as JSON")
    t.add_argument("--plot", metavar="OUT.png", type=path_arg, help="write a PNG: top view and error over time")
    t.set_defaults(handler=run_traj)

    s = kinds.add_parser(
        "suite",
        help="every method x sequence x run under a folder: tables and plots",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Score every run folder <root>/<method>/<sequence>/<run_k>/ (trajectory.tum, "
        "run.json, timing.csv) and write suite.md, suite.csv, suite.json and "
        "plots/*.png.",
        epilog=GT_RULE,
    )
    s.add_argument("runs_dir", metavar="RUNS_DIR", type=path_arg)
    s.add_argument("--gt-root", required=True, metavar="DIR", type=path_arg, help="folder with the ground truth of each sequence")
    s.add_argument(
        "--out",
        metavar="DIR",
        type=path_arg,
        help="output folder (default RUNS_DIR/eval), replaced whole; a non-empty folder that is not an "
        "earlier suite output is refused without --overwrite",
    )
    s.add_argument("--overwrite", action="store_true", help="replace a non-empty --out that is not a suite output")
    s.add_argument("--no-plots", action="store_true", help="tables only")
    _add_metric_options(s)
    from hybrid_vio.progress import add_progress_args

    add_progress_args(s)
    s.set_defaults(handler=run_suite)

    _register_plugins(kinds)


def _register_plugins(kinds) -> None:
    import hybrid_vio.cli as package

    for m in sorted(pkgutil.iter_modules(package.__path__), key=lambda m: m.name):
        if m.name.startswith("eval_") and m.name != "eval_cmd":
            module = importlib.import_module(f"hybrid_vio.cli.{m.name}")
            if hasattr(module, "register_eval"):
                module.register_eval(kinds)


def _options(args):
    from hybrid_vio.eval.evaluate import EvalOptions, RpeDelta

    deltas = tuple(args.rpe) if args.rpe else (RpeDelta.parse("1f"), RpeDelta.parse("1m"))
    return EvalOptions(
        align=args.align,
        t_max_diff_s=args.t_max_diff,
        t_offset_s=args.t_offset,
        align_first=args.align_first,
        rpe_deltas=deltas,
        rpe_pairs_from=args.rpe_pairs_from,
    )


def run_traj(args) -> int:
    from hybrid_vio.eval.evaluate import evaluate_trajectory
    from hybrid_vio.eval.report import to_json, traj_text, write_text_atomic
    from hybrid_vio.io.trajectory_formats import read_trajectory

    inputs = {
        "--gt": args.gt,
        "--est": args.est,
        "--gt-times": args.gt_times,
        "--est-times": args.est_times,
        "--gt-images": args.gt_images,
        "--est-images": args.est_images,
    }
    refuse_own_input("--json", args.json, inputs)
    refuse_own_input("--plot", args.plot, inputs)
    if args.json and args.plot and Path(args.json).resolve() == Path(args.plot).resolve():
        from hybrid_vio.errors import UsageError

        raise UsageError(f"--json and --plot are the same file {args.json}")
    from hybrid_vio.io.atomic import check_writable

    for out in (args.json, args.plot):
        if out:
            check_writable(out)
    options = _options(args)
    gt = read_trajectory(args.gt, args.gt_format, times=args.gt_times, images=args.gt_images)
    est = read_trajectory(args.est, args.est_format, times=args.est_times, images=args.est_images)
    ev = evaluate_trajectory(gt, est, options, skip_empty_rpe=args.rpe is None)
    print(traj_text(ev), end="")
    for w in ev.warnings:  # also in the report above; stderr so that a script's user sees it
        print(f"hvio eval traj: warning: {w}", file=sys.stderr)
    if args.json:
        write_text_atomic(args.json, to_json(ev.summary()))
    if args.plot:
        from hybrid_vio.eval.plots import plot_traj_evaluation

        plot_traj_evaluation(ev, args.plot, title=f"{Path(args.est).name} vs {Path(args.gt).name}")
    return 0


def run_suite(args) -> int:
    from hybrid_vio.eval import report
    from hybrid_vio.eval.suite import evaluate_suite
    from hybrid_vio.io.atomic import check_replaceable, check_writable, staged_folder

    out = Path(args.out) if args.out else Path(args.runs_dir) / "eval"
    refuse_own_input("--out", out, {"RUNS_DIR": args.runs_dir, "--gt-root": args.gt_root})
    check_replaceable(out, args.overwrite, SUITE_MARKER)  # before the work, not after it
    check_writable(out, folder=True)
    from hybrid_vio.progress import Reporter

    options = _options(args)
    res = evaluate_suite(args.runs_dir, args.gt_root, options, progress=Reporter.from_args(args))
    rows = report.suite_rows(res)
    md = report.suite_markdown(res, rows)
    with staged_folder(out, overwrite=args.overwrite, owned_marker=SUITE_MARKER) as tmp:
        report.write_text_atomic(tmp / "suite.md", md)
        report.write_text_atomic(tmp / "suite.csv", report.suite_csv(res, rows))
        report.write_text_atomic(tmp / SUITE_MARKER, report.suite_json(res, rows))
        if not args.no_plots:
            _suite_plots(res, tmp / "plots")
    print(md, end="")
    print(f"\nwritten: {out / 'suite.md'}, suite.csv, suite.json" + ("" if args.no_plots else ", plots/"))
    return 0


def _suite_plots(res, folder: Path) -> None:
    from hybrid_vio.eval import plots

    ate = {m: {} for m in res.methods()}
    for seq in res.sequences():
        first = {}
        for m in res.methods():
            ok = [r for r in res.cell(m, seq) if r.evaluation is not None]
            if ok:
                first[m] = ok[0].evaluation
                ate[m][seq] = [r.evaluation.ate.trans.rmse for r in ok]
        if first:
            plots.plot_suite_top_view(seq, first, folder / f"top_{seq}.png")
            plots.plot_suite_error_time(seq, first, folder / f"ate_time_{seq}.png")
    plots.plot_suite_box(ate, folder / "ate_box.png", res.options.align)
