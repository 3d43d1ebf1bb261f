"""``hvio train <model>``: training commands.

Each trainer is a module ``hybrid_vio/cli/train_<model>.py`` exposing
``register_train(subparsers)``; they are found by name, so a new trainer touches no other file.
"""

from __future__ import annotations

import importlib
import pkgutil

ORDER = 70


def _trainer_modules():
    import hybrid_vio.cli as package

    names = sorted(m.name for m in pkgutil.iter_modules(package.__path__) if m.name.startswith("train_") and m.name != "train_cmd")
    return [importlib.import_module(f"hybrid_vio.cli.{n}") for n in names]


def register(sub) -> None:
    p = sub.add_parser("train", help="train a model (from scratch, on CPU)")
    kinds = p.add_subparsers(dest="model_kind", metavar="MODEL")
    kinds.required = True
    for module in _trainer_modules():
        module.register_train(kinds)
