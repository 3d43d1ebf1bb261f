"""``hvio eval detector``: COCO mAP of a detector ONNX, run through the C++ runtime.

Joins the ``hvio eval`` group through ``register_eval(subparsers)`` (found by eval_cmd.py).
"""

from __future__ import annotations

import json
import os
from pathlib import Path


def register_eval(kinds) -> None:
    from hybrid_vio.eval.detector_eval import DEFAULT_MODEL

    p = kinds.add_parser("detector", help="COCO mAP@0.5 / @0.5:0.95 per class of the species detector")
    p.add_argument("--model", default=str(DEFAULT_MODEL), help=f"detector ONNX (default: the shipped {DEFAULT_MODEL.name})")
    p.add_argument("--images", required=True, help="folder of the images named in the annotations")
    p.add_argument("--annotations", required=True, help="COCO json with the ground truth boxes")
    p.add_argument("--json", help="write the report here (atomically)")
    p.add_argument("--max-images", type=int, default=0, help="evaluate only the first N images (0 = all)")
    p.set_defaults(handler=run_eval_detector)


def run_eval_detector(args) -> int:
    from hybrid_vio.eval.detector_eval import evaluate_detector

    report = evaluate_detector(args.model, args.images, args.annotations, args.max_images)
    text = json.dumps(report, indent=2)
    if args.json:
        out = Path(args.json)
        out.parent.mkdir(parents=True, exist_ok=True)
        tmp = out.with_name(out.name + ".tmp")
        tmp.write_text(text)
        os.replace(tmp, out)
    print(text)
    print(f"mAP@0.5 {report['map50']:.3f}  mAP@0.5:0.95 {report['map50_95']:.3f}  " +
          "  ".join(f"{n} {v['map50'] if v['map50'] is not None else float('nan'):.3f}" for n, v in report["per_class"].items()))
    return 0


if __name__ == "__main__":  # `python -m hybrid_vio.cli.eval_detector ...`: the same command outside `hvio eval`
    import argparse
    import sys

    from hybrid_vio.errors import HvioError

    parser = argparse.ArgumentParser(prog="hvio eval")
    register_eval(parser.add_subparsers(dest="command", required=True))
    ns = parser.parse_args(["detector", *sys.argv[1:]])
    try:
        sys.exit(ns.handler(ns))
    except HvioError as exc:
        print(f"hvio eval detector: error: {exc}", file=sys.stderr)
        sys.exit(exc.exit_code)
