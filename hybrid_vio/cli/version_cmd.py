"""``hvio version``: versions of the package, the C++ runtime and the libraries in use."""

from __future__ import annotations

import json

ORDER = 99


def register(sub) -> None:
    p = sub.add_parser("version", help="print versions of hvio, the C++ runtime and libraries (JSON)")
    p.set_defaults(handler=run)


def run(args) -> int:
    import onnxruntime
    import torch

    from hybrid_vio import __version__
    from hybrid_vio.runtime import native

    info = {
        "hybrid_vio": __version__,
        "runtime": native.versions(),
        "onnxruntime_python": onnxruntime.__version__,
        "torch": torch.__version__,
    }
    print(json.dumps(info, indent=2))
    return 0
