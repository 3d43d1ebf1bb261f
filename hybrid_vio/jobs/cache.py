"""The result cache of the jobs: a record (``job.json``) in each job's output folder.

A record holds the job's key (what the output depends on), the key's digest and the job's
result. A job whose folder holds a record with the same digest returns the stored result
without running; any other key runs the job again, and the rerun replaces the folder (the
commands write it whole), record included. The key of a job is built from content, never
from paths or times:

  simulate  scene, seed, duration_s, scale, depth maps, the scene file's parsed content (and
            the files it names: the rig's URDF), the package version
  run       the sequence's digest (its record's, or its file listing for a recording that was
            not simulated here), the resolved runtime config after the --set overrides (and the
            bytes of every model or vocabulary it loads), the other hvio run flags, the runtime
            binary's bytes (the hybrid_vio._runtime extension that `hvio run` executes)
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import importlib.util
import json
import os
from collections.abc import Iterable
from pathlib import Path
from typing import Any, TypeVar

from hybrid_vio.errors import InputError, RuntimeFailure

REPO = Path(__file__).resolve().parents[2]
RECORD = "job.json"
R = TypeVar("R")

# Models the runtime loads when the config leaves their key empty (their C++ defaults:
# reliability_weight.cpp, census_runner.cpp, loop_closer.cpp); a retrained model changes the key.
DEFAULT_MODEL_FILES = {
    ("census", "model"): "models/detector/uodd_detector.onnx",
    ("loop", "vocabulary"): "models/vocabulary/orb_k10_l4.bow",
}
DEFAULT_RELIABILITY_MODEL = "models/reliability/reliability.onnx"


def digest_of(key: dict[str, Any]) -> str:
    """sha256 of the key's canonical JSON (sorted keys): equal keys, equal digests."""
    return hashlib.sha256(json.dumps(key, sort_keys=True, separators=(",", ":")).encode()).hexdigest()


def file_sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


@functools.cache
def runtime_binary_sha256() -> str:
    """sha256 of the runtime extension `hvio run` executes (this tree's build)."""
    spec = importlib.util.find_spec("hybrid_vio._runtime")
    if spec is None or not spec.origin:
        raise RuntimeFailure("the C++ runtime extension hybrid_vio._runtime is not built; run `make setup`")
    return file_sha256(Path(spec.origin).resolve())


def _repo_file(value: str) -> Path | None:
    """The file a config string names (absolute, or relative to the repository root), if any."""
    if not value or "\n" in value or len(value) > 4096:
        return None
    path = Path(value) if os.path.isabs(value) else REPO / value
    return path if path.is_file() else None


def _named_files(tree: Any) -> dict[str, str]:
    """sha256 of every file named by a string anywhere in ``tree`` (a parsed config)."""
    found: dict[str, str] = {}
    stack = [tree]
    while stack:
        node = stack.pop()
        if isinstance(node, dict):
            stack.extend(node.values())
        elif isinstance(node, list):
            stack.extend(node)
        elif isinstance(node, str) and (path := _repo_file(node)) is not None:
            found[node] = file_sha256(path)
    return found


def scene_fingerprint(scene: str) -> dict[str, Any]:
    """The scene file's parsed content (comments do not count) and the files it names."""
    from hybrid_vio.config.loader import load_yaml
    from hybrid_vio.sim.config import BENCH_DIR

    path = Path(scene) if Path(scene).suffix in (".yaml", ".yml") else BENCH_DIR / f"{scene}.yaml"
    if not path.is_file():
        raise InputError(f"{path}: scene file not found (scene '{scene}')")
    content = load_yaml(path)
    return {"content": digest_of({"scene": content}), "files": _named_files(content)}


def config_fingerprint(config: Path, overrides: Iterable[str]) -> dict[str, Any]:
    """The runtime config as the C++ loader resolves it (``base:`` chain, then ``overrides``)
    and the bytes of the models and vocabulary the run loads."""
    from hybrid_vio.runtime import native

    resolved = native.resolve_config(str(config), [str(o) for o in overrides])
    files = _named_files(resolved)
    for (section, key), default in DEFAULT_MODEL_FILES.items():
        if not resolved.get(section, {}).get(key) and (path := _repo_file(default)) is not None:
            files[default] = file_sha256(path)
    learned = resolved.get("estimator", {}).get("weight_mode") == "learned"
    if learned and not resolved.get("inference", {}).get("reliability_model"):
        default = os.environ.get("HVIO_RELIABILITY_MODEL") or DEFAULT_RELIABILITY_MODEL
        if (path := _repo_file(default)) is not None:
            files[default] = file_sha256(path)
    return {"resolved": digest_of(resolved), "files": files}


def sequence_digest(seq: Path) -> str:
    """The digest of a sequence: its record's (a simulated one), else one of its file listing
    (relative paths and sizes: a recording is not re-read byte by byte for a key)."""
    record = read_record(seq)
    if record is not None:
        return record["digest"]
    if not seq.exists():
        raise InputError(f"{seq}: no such sequence (a run job needs its sequence first)")
    files = [seq] if seq.is_file() else sorted(p for p in seq.rglob("*") if p.is_file() and p.name != RECORD)
    listing = [[str(p.relative_to(seq)) if p != seq else p.name, p.stat().st_size] for p in files]
    return digest_of({"listing": listing})


def read_record(folder: Path) -> dict[str, Any] | None:
    """The record in ``folder``, or None where there is none or it cannot be read."""
    try:
        record = json.loads((folder / RECORD).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return record if isinstance(record, dict) and isinstance(record.get("digest"), str) else None


def cached_result(folder: Path, key: dict[str, Any], result_type: type[R]) -> R | None:
    """The stored result of the job with ``key`` in ``folder`` (``from_cache`` set), else None."""
    record = read_record(folder)
    if record is None or record["digest"] != digest_of(key):
        return None
    try:
        return result_type(**{**record["result"], "from_cache": True})
    except TypeError:  # a record written by another version of the result type
        return None


def write_record(folder: Path, key: dict[str, Any], result: Any) -> None:
    """Stores ``result`` (a dataclass) under ``key`` in ``folder`` (atomically)."""
    from hybrid_vio.io.atomic import write_text_atomic

    fields = {k: v for k, v in dataclasses.asdict(result).items() if k != "from_cache"}
    record = {"digest": digest_of(key), "key": key, "result": fields}
    write_text_atomic(folder / RECORD, json.dumps(record, indent=1, sort_keys=True, default=str) + "\n")


__all__ = [
    "RECORD",
    "cached_result",
    "config_fingerprint",
    "digest_of",
    "read_record",
    "runtime_binary_sha256",
    "scene_fingerprint",
    "sequence_digest",
    "write_record",
]
