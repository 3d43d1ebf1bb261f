"""Runtime configs: one C++ table and loader, seen from Python; overlays, --set, duplicate keys,
hvio check-config / hvio-run flags, and property-based fuzzing of both YAML loaders."""

from __future__ import annotations

import dataclasses
import json
import re
import subprocess
import tempfile
import typing
from pathlib import Path

import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from hybrid_vio.cli.main import main
from hybrid_vio.config import RuntimeConfig, load_config, load_yaml
from hybrid_vio.config.schema import config_table
from hybrid_vio.errors import ConfigError
from hybrid_vio.runtime import hvio_run_path, native

REPO = Path(__file__).resolve().parents[1]
CONFIGS = REPO / "configs" / "runtime"
DEFAULT = CONFIGS / "default.yaml"
SHIPPED = sorted(CONFIGS.glob("*.yaml"))


def _leaves(d: dict, prefix: str = "") -> dict:
    out = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        out.update(_leaves(v, key + ".") if isinstance(v, dict) else {key: v})
    return out


def _hvio_run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([hvio_run_path(), *args], capture_output=True, text=True, timeout=60)


# ------------------------------------------------------------------ shipped configs and parity
@pytest.mark.parametrize("path", SHIPPED, ids=[p.stem for p in SHIPPED])
def test_shipped_config_view_equals_the_cpp_echo_and_the_echo_is_valid(path, tmp_path):
    cfg = load_config(path, RuntimeConfig)
    view = dataclasses.asdict(cfg)
    assert view == native.check_config(str(path))
    assert cfg.name == path.stem
    # hvio-run, a separate program, prints the same resolution.
    run = _hvio_run("check-config", "--config", str(path))
    assert run.returncode == 0, run.stderr
    assert json.loads(run.stdout) == view
    # The echo (as run.json holds it) is itself a valid config that resolves to itself.
    echo = tmp_path / "echo.yaml"
    echo.write_text(json.dumps(view))
    assert native.resolve_config(str(echo), []) == view


def test_shipped_configs_are_short_overlays_of_default():
    # an overlay's base is default.yaml or a shipped config that is one (harbor_aqualoc: the
    # harbour's settings for the harbour's rig on another path), never a copy of its keys
    bases = {}
    for path in SHIPPED:
        lines = path.read_text().splitlines()
        assert len(lines) <= 40, path
        if path != DEFAULT:
            base = [line.split(":", 1)[1].strip() for line in lines if line.startswith("base:")]
            assert len(base) == 1 and (CONFIGS / base[0]).is_file(), path
            bases[path.name] = base[0]
    for name in bases:
        chain = [name]
        while chain[-1] != DEFAULT.name:
            chain.append(bases[chain[-1]])
            assert len(chain) <= 3, chain


def test_python_view_is_the_cpp_table():
    rows = config_table()
    keys = [r["key"] for r in rows]
    assert len(keys) == len(set(keys)) > 90
    defaults = dataclasses.asdict(RuntimeConfig())
    assert set(_leaves(defaults)) == set(keys)
    assert _leaves(defaults) == {r["key"]: r["default"] for r in rows}
    assert _leaves(defaults) == _leaves(native.resolve_config("", [])) | {"name": ""}
    est = {f.name: f for f in dataclasses.fields(RuntimeConfig().estimator)}
    assert typing.get_args(est["weight_mode"].type) == ("uniform", "handmade", "learned")
    assert est["huber_k"].type is float and est["huber_k"].metadata["allowed"] == "> 0"
    assert est["solver_iterations"].type is int
    assert type(RuntimeConfig().imu).__name__ == "ImuNoiseConfig"


# ------------------------------------------------------------------ overlays and strictness
def test_overlay_lists_only_what_differs(tmp_path):
    (tmp_path / "sub").mkdir()
    over = tmp_path / "sub" / "over.yaml"
    over.write_text(f"base: {DEFAULT}\nname: over\nestimator:\n  factorization: qr\n")
    top = tmp_path / "top.yaml"
    top.write_text("base: sub/over.yaml\nfrontend:\n  klt:\n    window_px: 21\n")
    cfg = load_config(top)
    base = load_config(DEFAULT)
    assert (cfg.name, cfg.estimator.factorization, cfg.frontend.klt.window_px) == ("over", "qr", 21)
    assert cfg.estimator.solver_iterations == base.estimator.solver_iterations == 2
    assert dataclasses.replace(cfg.estimator, factorization="cholesky") == base.estimator


@pytest.mark.parametrize(
    "text,fragment",
    [
        ("smoother:\n  lag_frames: 4\n", ":3: unknown key 'smoother.lag_frames'"),
        ("smoother:\n  lag_s: two\n", ":3: key 'smoother.lag_s' has value 'two', expected a finite number"),
        ("imu:\n  gyro_noise_density: -1.0\n", ":3: key 'imu.gyro_noise_density' has value '-1.0', must be > 0"),
        ("inference:\n  intra_op_threads: 1.5\n", "key 'inference.intra_op_threads' has value '1.5', expected an integer"),
        ("estimator:\n  weight_mode: best\n", "expected one of uniform | handmade | learned"),
        ("estimator:\n  huber_k: .inf\n", "key 'estimator.huber_k' has value '.inf', expected a finite number"),
        ("estimator:\n  min_keyframe_interval_s: 0.5\n", ":3: key 'estimator.min_keyframe_interval_s' has value '0.5'"),
        ("estimator:\n  solver_iterations: 0\n", "key 'estimator.solver_iterations' has value '0', must be >= 1"),
        ("name: [unclosed\n", "not valid YAML"),
        ("estimator:\n  huber_k: 1\n  huber_k: 2\n", "key 'estimator.huber_k' appears twice, on lines 3 and 4"),
        ("name: !!python/object/apply:os.system ['echo pwned']\n", "key 'name' has value"),
    ],
)
def test_bad_overlays_are_config_errors_naming_file_key_and_value(tmp_path, text, fragment):
    path = tmp_path / "bad.yaml"
    path.write_text(f"base: {DEFAULT}\n{text}")
    with pytest.raises(ConfigError, match=re.escape(fragment)) as err:
        load_config(path)
    assert str(path) in str(err.value)


def test_missing_file_and_base_are_config_errors(tmp_path):
    with pytest.raises(ConfigError, match="not found or not readable"):
        load_config(tmp_path / "nope.yaml")
    path = tmp_path / "a.yaml"
    path.write_text("base: missing.yaml\n")
    with pytest.raises(ConfigError, match=re.escape(f"{path}:1: key 'base' has value 'missing.yaml': no such file")):
        load_config(path)


# ------------------------------------------------------------------ duplicate keys, both loaders
def test_duplicate_keys_are_errors_in_both_loaders(tmp_path):
    path = tmp_path / "dup.yaml"
    path.write_text("name: a\nestimator:\n  huber_k: 1.0\nname: b\n")
    message = f"{path}: key 'name' appears twice, on lines 1 and 4"
    with pytest.raises(ConfigError, match=re.escape(message)):
        load_yaml(path)  # Python (every config of the package)
    with pytest.raises(ConfigError, match=re.escape(message)):
        native.resolve_config(str(path), [])  # C++ (runtime configs)
    path.write_text("a:\n  b: 1\n  c: 2\n  b: 3\n")
    with pytest.raises(ConfigError, match=re.escape("key 'b' appears twice, on lines 2 and 4")):
        load_yaml(path)
    path.write_text("base: &b {x: 1}\nother:\n  <<: *b\n  x: 2\n")
    assert load_yaml(path)["other"] == {"x": 2}  # a merge key overridden on purpose is no duplicate


# ------------------------------------------------------------------ --set
def test_overrides_resolve_in_python_cpp_and_the_cli(capsys):
    sets = ["estimator.weight_mode=uniform", "estimator.huber_k=2.5", "frontend.klt.window_px=21"]
    cfg = load_config(DEFAULT, overrides=sets)
    assert (cfg.estimator.weight_mode, cfg.estimator.huber_k, cfg.frontend.klt.window_px) == ("uniform", 2.5, 21)
    assert dataclasses.asdict(cfg) == native.resolve_config(str(DEFAULT), sets)
    assert main(["check-config", str(DEFAULT), *[a for s in sets for a in ("--set", s)]]) == 0
    assert json.loads(capsys.readouterr().out) == dataclasses.asdict(cfg)
    run = _hvio_run("check-config", "--config", str(DEFAULT), "--set", sets[0], "--set", sets[1])
    assert run.returncode == 0, run.stderr
    echo = json.loads(run.stdout)
    assert (echo["estimator"]["weight_mode"], echo["estimator"]["huber_k"]) == ("uniform", 2.5)


@pytest.mark.parametrize(
    "assignment,fragment",
    [
        ("estimator.wieght_mode=uniform", "unknown key 'estimator.wieght_mode'"),
        ("estimator.weight_mode=best", "key 'estimator.weight_mode' has value 'best'"),
        ("estimator.huber_k=-1", "key 'estimator.huber_k' has value '-1', must be > 0"),
        ("estimator.huber_k", "expected section.key=value"),
        ("smoother.lag_s=0.1", "key 'smoother.lag_s' has value '0.1', must be >= 2 estimator.keyframe_interval_s"),
    ],
)
def test_bad_overrides_are_config_errors_exit_3(capsys, assignment, fragment):
    with pytest.raises(ConfigError, match=re.escape(f"--set {assignment}: ")):
        load_config(DEFAULT, overrides=[assignment])
    assert main(["check-config", str(DEFAULT), "--set", assignment]) == 3
    assert fragment in capsys.readouterr().err
    run = _hvio_run("check-config", "--config", str(DEFAULT), "--set", assignment)
    assert run.returncode == 3 and fragment in run.stderr, run.stderr


def test_check_config_list_prints_every_key(capsys):
    assert main(["check-config", "--list"]) == 0
    out = capsys.readouterr().out
    for row in config_table():
        assert f"| `{row['key']}` | {row['type']} |" in out
    assert main(["check-config"]) == 2


# ------------------------------------------------------------------ hvio-run flags
@pytest.mark.parametrize(
    "args,fragment",
    [
        (
            ["run", "--seq", "s", "--config", "c", "--out", "o", "--max-duration-s", "abc"],
            "--max-duration-s must be a number of seconds >= 0, got 'abc'",
        ),
        (["run", "--seq", "s", "--config", "c", "--out", "o", "--max-duration-s", "-1"], "got '-1'"),
        (["run", "--seq", "s", "--config", "c", "--out", "o", "--max-durations", "3"], "unknown flag --max-durations"),
        (["check-config", "--config", "c", "--seq", "s"], "unknown flag --seq"),
        (["check-config", "--config", "a", "--config", "b"], "flag --config given twice"),
        (["version", "--verbose", "1"], "unknown flag --verbose"),
        (["bogus"], "unknown command 'bogus'"),
    ],
)
def test_hvio_run_refuses_bad_flags_with_exit_2(args, fragment):
    run = _hvio_run(*args)
    assert run.returncode == 2, (run.returncode, run.stderr)
    assert fragment in run.stderr


def test_hvio_run_run_takes_set_through_the_same_checks(tmp_path):
    run = _hvio_run(
        "run", "--seq", str(tmp_path), "--config", str(DEFAULT), "--out", str(tmp_path / "o"), "--set", "estimator.weight_mode=bogus"
    )
    assert run.returncode == 3 and "key 'estimator.weight_mode' has value 'bogus'" in run.stderr, run.stderr
    assert not (tmp_path / "o").exists()


# ------------------------------------------------------------------ fuzzing both loaders
_BAD_VALUES = [
    "abc",
    "1.5",
    "-1",
    "0",
    ".nan",
    ".inf",
    "-.inf",
    "[1, 2]",
    "{a: 1}",
    "",
    "~",
    "true",
    "1e400",
    '"3"',
    "99999999999999999999",
    "0x1F",
    "- x",
    ": :",
    "'",
    '"',
    "&a",
    "*a",
    "!!binary AA",
    "\t",
]


@st.composite
def _mutated_config(draw) -> bytes:
    """A shipped config, then a few random edits of the kinds real files get wrong."""
    data = bytearray(draw(st.sampled_from(SHIPPED)).read_bytes())
    for _ in range(draw(st.integers(1, 3))):
        kind = draw(st.sampled_from(["truncate", "flip", "value", "duplicate", "insert"]))
        lines = data.split(b"\n")
        if kind == "truncate":
            data = data[: draw(st.integers(0, len(data)))]
        elif kind == "flip" and data:
            i = draw(st.integers(0, len(data) - 1))
            data[i] = draw(st.integers(0, 255))
        elif kind == "value":
            i = draw(st.integers(0, len(lines) - 1))
            if b":" in lines[i]:
                head = lines[i].split(b":", 1)[0]
                lines[i] = head + b": " + draw(st.sampled_from(_BAD_VALUES)).encode()
            data = bytearray(b"\n".join(lines))
        elif kind == "duplicate":
            i = draw(st.integers(0, len(lines) - 1))
            lines.insert(draw(st.integers(0, len(lines))), lines[i])
            data = bytearray(b"\n".join(lines))
        else:
            key = draw(st.sampled_from([r["key"] for r in _TABLE]))
            section, _, leaf = key.rpartition(".")
            text = f"{section}:\n  {leaf}: {draw(st.sampled_from(_BAD_VALUES))}" if section else f"{leaf}: x"
            lines.insert(draw(st.integers(0, len(lines))), text.encode())
            data = bytearray(b"\n".join(lines))
    return bytes(data)


_TABLE = config_table()
_FUZZ = settings(max_examples=1000, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@_FUZZ
@given(data=_mutated_config())
def test_fuzzed_configs_load_or_fail_with_a_config_error(data):
    with tempfile.TemporaryDirectory() as d:
        (Path(d) / "default.yaml").write_bytes(DEFAULT.read_bytes())
        path = Path(d) / "fuzzed.yaml"
        path.write_bytes(data)
        for load in (lambda: native.resolve_config(str(path), []), lambda: load_yaml(path)):
            try:
                result = load()
            except ConfigError as exc:
                assert d in str(exc) and (
                    "key '" in str(exc)
                    or "YAML" in str(exc)
                    or "top level" in str(exc)
                    or "UTF-8" in str(exc)
                    or "not found" in str(exc)
                    or "not a name" in str(exc)
                ), str(exc)
            else:
                assert result is None or isinstance(result, (dict, list, str, int, float))


@_FUZZ
@given(
    key=st.one_of(st.sampled_from([r["key"] for r in _TABLE]), st.text(max_size=30)),
    value=st.one_of(st.sampled_from(_BAD_VALUES), st.text(max_size=20)),
)
@example(key="name", value='"\\\x80')  # a cut escape: yaml-cpp quotes half a UTF-8 character
def test_fuzzed_overrides_resolve_or_fail_naming_the_set(key, value):
    assignment = f"{key}={value}"
    try:
        resolved = native.resolve_config(str(DEFAULT), [assignment])
    except ConfigError as exc:
        # A bad value names its --set; a relation it breaks names both keys and where each came from.
        assert str(exc).startswith("--set ") or str(DEFAULT) in str(exc) or f"from --set {assignment}" in str(exc), str(exc)
    else:
        assert _leaves(resolved).keys() == {r["key"] for r in _TABLE}
