"""``hvio survey``: one command from a recording to a report a person can open.

    hvio survey --seq SEQ --config configs/runtime/<name>.yaml --out DIR [--reconstruct N]

Runs the pipeline (the same run as ``hvio run``, into DIR/run), scores it against the
recording's ground truth where there is one (as ``hvio eval traj``), runs the shipped species
detector on the keyframes, reports the census and the loops the run made, rebuilds the N
animals seen most often (--reconstruct N), and writes DIR/report.html (self-contained: inline
CSS, images embedded), DIR/report.md and DIR/survey.json. A stage that did not run is marked
so in the report, with the reason. DIR is built under a temporary
name and appears whole, or not at all. Exit code 5 when the run's status is 'failed' (the
report is still written: it says why). See docs/survey.md.
"""

from __future__ import annotations

import shlex
import sys
from pathlib import Path

from hybrid_vio.cli.args import float_in, int_in, path_arg, refuse_own_input
from hybrid_vio.progress import Reporter, add_progress_args

ORDER = 25


def register(sub) -> None:
    from hybrid_vio.cli.run_cmd import add_pipeline_args

    p = sub.add_parser(
        "survey",
        help="run, evaluate and detect on a recording; write DIR/report.html",
        description=__doc__.split("\n\n")[2].replace("\n", " "),
    )
    add_pipeline_args(p)
    p.add_argument(
        "--out",
        required=True,
        type=path_arg,
        metavar="DIR",
        help="report folder; an earlier survey there is replaced, any other non-empty folder is refused without --overwrite",
    )
    p.add_argument("--overwrite", action="store_true", help="replace a non-empty DIR that is not a survey output")
    p.add_argument(
        "--reconstruct",
        type=int_in(0),
        default=0,
        metavar="N",
        help="rebuild the N animals the census saw most often as 3D Gaussians (simulated sequences)",
    )
    p.add_argument(
        "--reconstruct-budget-s", type=float_in(1, None), default=110.0, metavar="S", help="training time per specimen (default 110 s)"
    )
    p.add_argument("--no-detect", action="store_true", help="skip the species detector")
    p.add_argument("--no-mcap", action="store_true", help="skip DIR/run/run.mcap")
    add_progress_args(p)
    p.set_defaults(handler=run)


def survey(args, reporter: Reporter, command: str):
    """Checks, runs every stage into a staged DIR and writes the report; returns the
    :class:`~hybrid_vio.report.results.SurveyReport` (for ``hvio demo``)."""
    from hybrid_vio.cli.run_cmd import check_inputs
    from hybrid_vio.io.atomic import check_replaceable, check_writable, staged_folder
    from hybrid_vio.report.survey import SURVEY_MARKER, SurveyOptions, run_survey, write_report

    out = Path(args.out)
    refuse_own_input(
        "--out", out, {"--seq": args.seq, "--config": args.config, "--rig": args.rig, "--topic-map": args.topic_map, "--calib": args.calib}
    )
    kind = check_inputs(args)  # the config and the recording, before any work
    check_replaceable(out, args.overwrite, SURVEY_MARKER)
    check_writable(out, folder=True)
    options = SurveyOptions(
        reconstruct=args.reconstruct, reconstruct_budget_s=args.reconstruct_budget_s, detect=not args.no_detect, mcap=not args.no_mcap
    )
    with staged_folder(out, overwrite=args.overwrite, owned_marker=SURVEY_MARKER) as tmp:
        report = run_survey(args, kind, tmp, options, reporter, command)
        write_report(report, tmp)
    return report


def print_summary(report, out: Path) -> None:
    """The overview, the census (Table 2, and its errors where the truth exists) and the
    detection table in the terminal, and where the report is."""
    from hybrid_vio.report.blocks import Table, table_text
    from hybrid_vio.report.results import DetectionResult, NotRun
    from hybrid_vio.report.sections import detection_table, section_census, section_overview

    print(table_text(section_overview(report).blocks[0]))
    if not isinstance(report.census, NotRun):
        for b in section_census(report.census).blocks:
            if isinstance(b, Table) and b.table_id in ("census-table", "census-truth"):
                print()
                print(table_text(b) + (f"\n({b.caption})" if b.caption else ""))
    if isinstance(report.detections, DetectionResult):
        print()
        print(table_text(detection_table(report.detections)))
    print(f"\nreport: {(out / 'report.html').resolve()}")
    print(f"        {out / 'report.md'}, {out / 'survey.json'}")


def command_line(args) -> str:
    """The survey's command as the report states it (from the parsed flags, not sys.argv:
    the command also runs in process, from ``hvio demo`` and the tests)."""
    parts = ["hvio", "survey", "--seq", str(args.seq), "--config", str(args.config), "--out", str(args.out)]
    parts += [x for o in args.overrides for x in ("--set", o)]
    for flag in ("kind", "topic_map", "rig", "max_duration_s", "reconstruct", "reconstruct_budget_s"):
        value = getattr(args, flag, None)
        if flag == "reconstruct_budget_s" and not getattr(args, "reconstruct", 0):
            continue
        if value:
            parts += [f"--{flag.replace('_', '-')}", str(value)]
    if args.calib:
        parts += ["--calib", *map(str, args.calib)]
    parts += [f"--{f.replace('_', '-')}" for f in ("no_detect", "no_mcap") if getattr(args, f, False)]
    return " ".join(shlex.quote(p) for p in parts)


def run(args) -> int:
    report = survey(args, Reporter.from_args(args), command_line(args))
    print_summary(report, Path(args.out))
    if report.health.status != "ok":
        print(f"hvio survey: run {report.health.status}: " + "; ".join(report.health.reasons), file=sys.stderr)
    return 5 if report.health.status == "failed" else 0
