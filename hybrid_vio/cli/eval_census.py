"""``hvio eval census``: a run's census (animals.csv, census.json) against the simulator's truth.

Joins the ``hvio eval`` group through ``register_eval(subparsers)`` (found by eval_cmd.py).
"""

from __future__ import annotations

import json

from hybrid_vio.cli.args import float_in, path_arg, refuse_own_input


def register_eval(kinds) -> None:
    from hybrid_vio.census.evaluate import DEFAULT_MATCH_RADIUS_M, DEFAULT_MIN_SPAN_S

    p = kinds.add_parser(
        "census", help="per species counts, double counts, misses and position error of a run's census against the simulator's true animals"
    )
    p.add_argument("--run", required=True, type=path_arg, help="run folder made with census.enabled")
    p.add_argument("--gt", required=True, type=path_arg, help="the simulated sequence (animals.json, annotations)")
    p.add_argument("--json", type=path_arg, help="write the report here (atomically)")
    p.add_argument(
        "--oracle-boxes",
        action="store_true",
        help="require that the run's census ran on the simulator's true boxes (hvio run --oracle-boxes)",
    )
    p.add_argument(
        "--match-radius",
        type=float_in(0.0, lo_open=True, unit=" m"),
        default=DEFAULT_MATCH_RADIUS_M,
        help=f"a counted animal matches a true one within this, m (default {DEFAULT_MATCH_RADIUS_M})",
    )
    p.add_argument(
        "--min-span",
        type=float_in(0.0, unit=" s"),
        default=DEFAULT_MIN_SPAN_S,
        help=f"a true animal was seen when boxed over at least this long, s (default {DEFAULT_MIN_SPAN_S})",
    )
    p.set_defaults(handler=run_eval_census)


def run_eval_census(args) -> int:
    from hybrid_vio.census.evaluate import evaluate_census, report_text
    from hybrid_vio.errors import InputError
    from hybrid_vio.io.atomic import check_writable, write_text_atomic

    refuse_own_input("--json", args.json, {"--run": args.run, "--gt": args.gt})
    if args.json:
        check_writable(args.json)
    report = evaluate_census(args.run, args.gt, args.match_radius, args.min_span)
    if args.oracle_boxes and not report["source"].startswith("oracle"):
        raise InputError(
            f"{args.run}: --oracle-boxes, but its census ran on '{report['source']}' (make the run with hvio run --oracle-boxes)"
        )
    if args.json:
        write_text_atomic(args.json, json.dumps(report, indent=2))
    print(report_text(report))
    return 0
