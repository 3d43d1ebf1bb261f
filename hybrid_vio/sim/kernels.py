"""The simulator's C++ kernels (sim_cpp/, built by `make setup` as hybrid_vio/sim/_native*.so),
imported once here so a tree without them fails with what to do, not a bare ImportError."""

from __future__ import annotations

from hybrid_vio.errors import RuntimeFailure

try:
    from hybrid_vio.sim import _native as native
except ImportError as exc:  # not built (fresh clone, or HVIO_BUILD_SIM=OFF)
    raise RuntimeFailure(
        f"the simulator's C++ kernels hybrid_vio/sim/_native are not built ({exc}): run `make setup` (CMake option HVIO_BUILD_SIM=ON)"
    ) from None

__all__ = ["native"]
