"""``hvio export``: torch -> ONNX with the model contract (export/CONTRACT.md)."""

from __future__ import annotations

import json
import math

from hybrid_vio.cli.args import int_in, path_arg, refuse_own_input

ORDER = 80


def register(sub) -> None:
    p = sub.add_parser("export", help="export a trained model to ONNX with its contract")
    kinds = p.add_subparsers(dest="model_kind", metavar="MODEL")
    kinds.required = True
    r = kinds.add_parser("reliability", help="export reliability_net (a checkpoint, or --init for a seeded untrained net)")
    src = r.add_mutually_exclusive_group(required=True)
    src.add_argument("--checkpoint", type=path_arg, help="state_dict saved by training (.pt, loaded with weights_only=True)")
    src.add_argument("--init-seed", type=int_in(0), help="export an untrained net with this seed (pipeline checks)")
    r.add_argument("--out", required=True, type=path_arg, help="output .onnx path")
    r.add_argument("--model-version", default="0.1.0")
    r.add_argument("--sigma-ref-px", type=float, help="replace the checkpoint's sigma_ref_px (w = sigma_ref^2 / sigma^2)")
    r.set_defaults(handler=run_reliability)
    d = kinds.add_parser("detector", help="export the species detector from a training checkpoint")
    d.add_argument("--checkpoint", required=True, type=path_arg, help="best.pt / last.pt of hvio train detector (weights_only load)")
    d.add_argument("--out", required=True, type=path_arg, help="output .onnx path")
    d.add_argument("--model-version", help="default: model_version of the training config")
    d.set_defaults(handler=run_detector)


def run_reliability(args) -> int:
    _check_out(args)
    import torch

    from export.reliability import export_reliability_net
    from hybrid_vio.errors import InputError, ModelError
    from hybrid_vio.runtime import native
    from reliability_net.model import ReliabilityNet

    model = ReliabilityNet()
    if args.checkpoint:
        try:
            state = torch.load(args.checkpoint, map_location="cpu", weights_only=True)
            model.load_state_dict(state)
        except Exception as exc:  # torch raises UnpicklingError, RuntimeError, OSError, ...
            raise ModelError(f"{args.checkpoint}: not a reliability_net state_dict ({exc})") from None
    else:
        torch.manual_seed(args.init_seed)
    if args.sigma_ref_px is not None:
        if not args.sigma_ref_px > 0:
            raise InputError(f"--sigma-ref-px: {args.sigma_ref_px} is not positive")
        model.log_var_ref.fill_(2.0 * math.log(args.sigma_ref_px))
    export_reliability_net(model, args.out, args.model_version)
    _honour_umask(args.out)
    info = native.model_info(args.out)  # the C++ runtime must accept what we wrote
    print(
        json.dumps(
            {
                "written": args.out,
                "contract": info["contract"],
                "checked_by": f"C++ runtime with onnxruntime {info['onnxruntime_version']}",
            },
            indent=2,
        )
    )
    return 0


def run_detector(args) -> int:
    _check_out(args)
    from export.detector import export_detector, load_checkpoint
    from hybrid_vio.runtime import native

    model, cfg = load_checkpoint(args.checkpoint)
    m = cfg["model"]
    export_detector(
        model, args.out, cfg["class_names"], m["input_width"], m["input_height"], args.model_version or cfg.get("model_version", "0.0.0")
    )
    _honour_umask(args.out)
    detector = native.Detector(args.out)  # the C++ runtime must accept what we wrote
    print(
        json.dumps(
            {"written": args.out, "contract": json.loads(detector.contract_json), "checked_by": "C++ hvio::perception::Detector"}, indent=2
        )
    )
    return 0


def _check_out(args) -> None:
    """The output's flags, before torch and the runtime load (seconds) and the export runs."""
    from hybrid_vio.io.atomic import check_writable

    refuse_own_input("--out", args.out, {"--checkpoint": args.checkpoint})
    check_writable(args.out)


def _honour_umask(path: str) -> None:
    """The exporters write through mkstemp (0600, or a fixed 0644): give the model the mode the
    user's umask asks for, as any other output."""
    import os

    from hybrid_vio.io.atomic import file_mode

    os.chmod(path, file_mode())
