"""The bag-of-words vocabulary of loop closure (docs/loop_closure.md, "Place recognition").

Training runs in C++ (``runtime_cpp/src/loop/vocabulary.cpp``, the loop thread's own code);
this module picks the images, spreads them evenly over each source, and writes the provenance
file beside the vocabulary: what it was trained on, with which parameters, and its checksum.
"""

from __future__ import annotations

import datetime as _dt
import hashlib
import json
from dataclasses import asdict, dataclass
from pathlib import Path

from hybrid_vio.errors import InputError

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff")


@dataclass(frozen=True)
class VocabularyParams:
    branching: int = 10
    levels: int = 4
    iterations: int = 12
    seed: int = 0
    orb_features: int = 600


@dataclass(frozen=True)
class Source:
    path: str
    found: int
    used: list[str]


def source_images(path: Path, max_images: int) -> Source:
    """The images of one source (a file, or a folder searched recursively, sorted), thinned
    evenly to at most ``max_images`` so that one large set does not drown the others."""
    if path.is_file():
        found = [path]
    elif path.is_dir():
        found = sorted(p for p in path.rglob("*") if p.suffix.lower() in IMAGE_SUFFIXES and p.is_file())
    else:
        raise InputError(f"{path}: no such image or folder (--images)")
    if not found:
        raise InputError(f"{path}: no images ({', '.join(IMAGE_SUFFIXES)}) in this folder (--images)")
    step = max(1.0, len(found) / max_images)
    used = [found[int(i * step)] for i in range(min(max_images, len(found)))]
    return Source(str(path), len(found), [str(p) for p in used])


def train_vocabulary(sources: list[Path], out: Path, params: VocabularyParams, max_per_source: int, command: str | None = None) -> dict:
    """Trains the vocabulary on the sources' images; writes ``out`` and ``out`` + ``.json``
    (``command``: how it was made, for the provenance)."""
    from hybrid_vio.io.atomic import check_writable, write_text_atomic
    from hybrid_vio.runtime import native

    check_writable(out)
    picked = [source_images(Path(s), max_per_source) for s in sources]
    images = [p for s in picked for p in s.used]
    described = native.train_vocabulary(
        images, params.branching, params.levels, params.iterations, params.seed, params.orb_features, str(out)
    )
    provenance = {
        "format": "HVIOBOW1 (runtime_cpp/src/loop/vocabulary.cpp)",
        "sha256": hashlib.sha256(out.read_bytes()).hexdigest(),
        "params": asdict(params),
        "vocabulary": described,
        "sources": [{"path": s.path, "images_found": s.found, "images_used": len(s.used)} for s in picked],
        "command": command,
        "created_utc": _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
    }
    write_text_atomic(provenance_path(out), json.dumps(provenance, indent=1) + "\n")
    return provenance


def provenance_path(vocabulary: Path) -> Path:
    return vocabulary.with_name(vocabulary.name + ".json")
