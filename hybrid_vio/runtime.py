"""Access to the C++ runtime in process (the ``hybrid_vio._runtime`` extension module).

The extension is built by ``make setup`` (CMake, runtime_cpp/). Importing this module fails
with a :class:`~hybrid_vio.errors.RuntimeFailure` that says how to build it, rather than a
bare ImportError.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

from hybrid_vio.errors import RuntimeFailure


def _default_ort_library() -> str | None:
    """The onnxruntime wheel's own library: the one release used by Python and C++ alike."""
    try:
        import onnxruntime
    except ImportError:
        return None
    capi = Path(onnxruntime.__file__).parent / "capi"
    candidates = sorted(capi.glob("libonnxruntime.so*"))
    return str(candidates[0]) if candidates else None


if not os.environ.get("HVIO_ORT_LIBRARY"):
    _lib = _default_ort_library()
    if _lib:
        os.environ["HVIO_ORT_LIBRARY"] = _lib

try:
    from hybrid_vio import _runtime as native  # noqa: E402
except ImportError as exc:  # pragma: no cover - depends on the build state
    raise RuntimeFailure(f"the C++ runtime extension hybrid_vio._runtime is not built ({exc}); run `make setup`") from None


def hvio_run_path() -> str:
    """Path of the ``hvio-run`` program built beside this package (the same build as the
    extension), else $HVIO_RUN, else the one on PATH."""
    built = Path(__file__).resolve().parents[1] / "build" / "runtime" / "hvio-run"
    for candidate in (os.environ.get("HVIO_RUN"), str(built) if built.exists() else None, shutil.which("hvio-run")):
        if candidate:
            return candidate
    raise RuntimeFailure("hvio-run not found (build/runtime/hvio-run, $HVIO_RUN, PATH); run `make setup`")


__all__ = ["native", "hvio_run_path"]
