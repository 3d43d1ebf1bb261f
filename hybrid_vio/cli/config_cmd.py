"""``hvio check-config FILE [--set K=V]... | --list``: resolve a runtime config and print it.

The C++ loader resolves the file (its ``base:`` chain, then each ``--set``) exactly as
``hvio run`` and ``hvio-run`` will; ``--list`` prints every key of the C++ option tables.
"""

from __future__ import annotations

import dataclasses
import json
import sys

ORDER = 90


def register(sub) -> None:
    p = sub.add_parser(
        "check-config",
        help="validate a configs/runtime/*.yaml file and print it resolved",
        description="Resolve a runtime config (base: chain, then --set overrides) with the C++ "
        "loader and print every value as JSON, or list every key (--list).",
    )
    p.add_argument("path", nargs="?", help="runtime config YAML")
    p.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="SECTION.KEY=VALUE",
        help="override one key (repeatable), e.g. --set estimator.weight_mode=uniform",
    )
    p.add_argument("--list", action="store_true", help="print every key (type, allowed values, built-in default, doc) as a Markdown table")
    p.set_defaults(handler=run)


def key_table_markdown() -> str:
    """Every runtime config key as a Markdown table, from the C++ option table."""
    from hybrid_vio.config.schema import config_table

    lines = ["| key | type | allowed | built-in default | what it does |", "|---|---|---|---|---|"]
    for row in config_table():
        default = json.dumps(row["default"])
        lines.append(f"| `{row['key']}` | {row['type']} | {row['allowed']} | `{default}` | {row['doc']} |")
    return "\n".join(lines)


def run(args) -> int:
    from hybrid_vio.config import load_config

    if args.list == bool(args.path) or (args.list and args.overrides):
        print("hvio check-config: error: give a config file (with any --set) or --list alone", file=sys.stderr)
        return 2
    if args.list:
        print(key_table_markdown())
        return 0
    cfg = load_config(args.path, overrides=args.overrides)
    print(json.dumps(dataclasses.asdict(cfg), indent=2))
    return 0
