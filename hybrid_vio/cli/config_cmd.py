"""``hvio check-config FILE``: validate a runtime config with both loaders (Python and C++)."""

from __future__ import annotations

import dataclasses
import json


ORDER = 90


def register(sub) -> None:
    p = sub.add_parser("check-config", help="validate a configs/runtime/*.yaml file and print it resolved")
    p.add_argument("path", help="runtime config YAML")
    p.set_defaults(handler=run)


def run(args) -> int:
    from hybrid_vio.config import RuntimeConfig, load_config
    from hybrid_vio.runtime import native

    cfg = load_config(args.path, RuntimeConfig)
    native.check_config(args.path)  # the onboard runtime must accept the very same file
    print(json.dumps(dataclasses.asdict(cfg), indent=2))
    return 0
