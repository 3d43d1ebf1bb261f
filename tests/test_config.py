"""Config loading: strict in Python, and the same verdict as the C++ loader."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from hybrid_vio.config import RuntimeConfig, load_config
from hybrid_vio.errors import ConfigError
from hybrid_vio.runtime import native

DEFAULT = Path(__file__).resolve().parents[1] / "configs" / "runtime" / "default.yaml"


def _variant(tmp_path: Path, old: str, new: str) -> Path:
    text = DEFAULT.read_text()
    assert old in text, old
    path = tmp_path / "variant.yaml"
    path.write_text(text.replace(old, new, 1))
    return path


def test_shipped_runtime_configs_load_in_python_and_cpp(repo_root):
    files = sorted((repo_root / "configs" / "runtime").glob("*.yaml"))
    assert files
    for path in files:
        cfg = load_config(path, RuntimeConfig)
        cpp = native.check_config(str(path))
        assert cpp["name"] == cfg.name
        assert cpp["smoother"]["lag_s"] == cfg.smoother.lag_s
        assert cpp["imu"]["gyro_noise_density"] == cfg.imu.gyro_noise_density
        assert cpp["inference"]["intra_op_threads"] == cfg.inference.intra_op_threads


@pytest.mark.parametrize(
    "old,new,fragment",
    [
        ("  lag_s: 2.0", "  lag_s: 2.0\n  lag_frames: 4", "unknown key 'smoother.lag_frames'"),
        ("  gravity_mps2: 9.81\n", "", "missing key 'imu.gravity_mps2'"),
        ("lag_s: 2.0", "lag_s: two", "smoother.lag_s"),
        ("gyro_noise_density: 1.6968e-4", "gyro_noise_density: -1.0", "gyro_noise_density must be > 0"),
        ("intra_op_threads: 1", "intra_op_threads: 1.5", "inference.intra_op_threads"),
        ("name: default", "name: [unclosed", "not valid YAML"),
        ("  min_keyframe_interval_s: 0.14", "  min_keyframe_interval_s: 0.5", "min_keyframe_interval_s must be within"),
        ("  solver_iterations: 2", "  solver_iterations: 0", "solver_iterations must be >= 1"),
    ],
)
def test_bad_files_are_rejected_by_both_loaders(tmp_path, old, new, fragment):
    path = _variant(tmp_path, old, new)
    with pytest.raises(ConfigError, match=re.escape(fragment)) as py_err:
        load_config(path, RuntimeConfig)
    assert str(path) in str(py_err.value)
    with pytest.raises(ConfigError) as cpp_err:
        native.check_config(str(path))
    assert str(path) in str(cpp_err.value)


def test_missing_file_is_a_config_error(tmp_path):
    with pytest.raises(ConfigError, match="not readable"):
        load_config(tmp_path / "nope.yaml", RuntimeConfig)


def test_yaml_is_loaded_safely(tmp_path):
    path = tmp_path / "evil.yaml"
    path.write_text("name: !!python/object/apply:os.system ['echo pwned']\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_config(path, RuntimeConfig)
