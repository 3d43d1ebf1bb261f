"""Exports a fine-tuned detector blended in weight space with the network it started from
(WiSE-FT), to keep what fine-tuning gained on renders without losing the real images:

    python -m detection_training.blend --checkpoint runs/train/detector_v15/last.pt \
        --with models/detector/uodd_detector.onnx --weight 0.5 --out OUT.onnx --model-version V

``--weight`` is the share of ``--with`` (0 = the fine-tuned net, 1 = the start point).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--checkpoint", required=True, type=Path, help="last.pt / best.pt of hvio train detector")
    ap.add_argument("--with", dest="start", required=True, type=Path, help="the exported detector it was fine-tuned from")
    ap.add_argument("--weight", required=True, type=float, help="share of --with in the blend (0..1)")
    ap.add_argument("--out", required=True, type=Path)
    ap.add_argument("--model-version", required=True)
    args = ap.parse_args(argv)

    from detection_training.onnx_weights import blend_with_onnx
    from export.detector import export_detector, load_checkpoint

    model, cfg = load_checkpoint(args.checkpoint)
    hw = (cfg["model"]["input_height"], cfg["model"]["input_width"])
    blend_with_onnx(model, args.start, hw, args.weight)
    contract = export_detector(model, args.out, cfg["class_names"], hw[1], hw[0], args.model_version)
    print(json.dumps({"out": str(args.out), "model_version": contract.model_version, "blend_weight_start": args.weight}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
