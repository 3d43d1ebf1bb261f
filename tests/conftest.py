"""Shared fixtures. Real data lives in ../shared/data beside the repository (never copied in);
tests that need it are skipped, saying so, where it is absent."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parents[1]
# ../shared/data beside the clone (CI, /work/main); HVIO_SHARED_DATA overrides it.
SHARED_DATA = Path(os.environ.get("HVIO_SHARED_DATA", REPO_ROOT.parent / "shared" / "data"))


@pytest.fixture
def euroc_micro() -> Path:
    path = SHARED_DATA / "euroc_v101_micro"
    if not path.is_dir():
        pytest.skip(f"real EuRoC fixture not found at {path} (../shared is absent)")
    return path


@pytest.fixture
def shared_data() -> Path:
    if not SHARED_DATA.is_dir():
        pytest.skip(f"shared data not found at {SHARED_DATA} (../shared is absent)")
    return SHARED_DATA


@pytest.fixture
def repo_root() -> Path:
    return REPO_ROOT


@pytest.fixture(scope="session")
def tank_survey_20s(tmp_path_factory) -> Path:
    """A simulated 20-s stereo tank survey at half resolution (seed 3), shared by the tests that
    run the pipeline on faulted copies and interrupt it."""
    from hybrid_vio.sim.config import load_scene
    from hybrid_vio.sim.simulate import simulate

    root = tmp_path_factory.mktemp("tank20")
    simulate(load_scene("tank_survey"), seed=3, out_dir=root / "seq", duration_s=20.0, render_scale=0.5)
    return root / "seq"
