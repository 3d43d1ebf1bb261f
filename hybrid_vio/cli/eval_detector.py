"""``hvio eval detector``: COCO mAP of a detector ONNX, run through the C++ runtime.

Joins the ``hvio eval`` group through ``register_eval(subparsers)`` (found by eval_cmd.py).
"""

from __future__ import annotations

import json

from hybrid_vio.cli.args import int_in, path_arg, refuse_own_input


def register_eval(kinds) -> None:
    from hybrid_vio.eval.detector_eval import DEFAULT_MODEL

    p = kinds.add_parser("detector", help="COCO mAP@0.5 / @0.5:0.95 per class of the species detector")
    p.add_argument("--model", default=str(DEFAULT_MODEL), type=path_arg, help=f"detector ONNX (default: the shipped {DEFAULT_MODEL.name})")
    p.add_argument("--images", required=True, type=path_arg, help="folder of the images named in the annotations")
    p.add_argument("--annotations", required=True, type=path_arg, help="COCO json with the ground truth boxes")
    p.add_argument("--json", type=path_arg, help="write the report here (atomically)")
    p.add_argument("--max-images", type=int_in(0), default=0, help="evaluate only the first N images (0 = all)")
    p.set_defaults(handler=run_eval_detector)


def run_eval_detector(args) -> int:
    from hybrid_vio.eval.detector_eval import evaluate_detector
    from hybrid_vio.io.atomic import check_writable, write_text_atomic

    refuse_own_input("--json", args.json, {"--model": args.model, "--images": args.images, "--annotations": args.annotations})
    if args.json:
        check_writable(args.json)  # before the detector runs over every image
    report = evaluate_detector(args.model, args.images, args.annotations, args.max_images)
    text = json.dumps(report, indent=2)
    if args.json:
        write_text_atomic(args.json, text)
    print(text)
    print(
        f"mAP@0.5 {report['map50']:.3f}  mAP@0.5:0.95 {report['map50_95']:.3f}  "
        + "  ".join(f"{n} {v['map50'] if v['map50'] is not None else float('nan'):.3f}" for n, v in report["per_class"].items())
    )
    return 0


if __name__ == "__main__":  # `python -m hybrid_vio.cli.eval_detector ...`: the same command outside `hvio eval`
    import sys

    from hybrid_vio.cli.main import main

    sys.exit(main(["eval", "detector", *sys.argv[1:]]))  # the same error mapping as hvio
