"""The learned reliability weight (issue 18): training, export, the C++ runtime's inference."""

from __future__ import annotations

import numpy as np
import onnxruntime as ort
import pytest
import torch

from export.contract import ModelContract, TensorSpec, attach_contract, read_contract
from export.reliability import INPUT_NAME, export_reliability_net
from hybrid_vio.errors import ConfigError, ModelError
from reliability_net.dataset import Observations, depth_at, landmark_points, reference_rows
from reliability_net.model import EVIDENCE_FEATURES, ReliabilityNet
from reliability_net.train import ObservationReplay, TrainOptions, calibrate_weight_scale, evaluate_nll, fit, learned_weight, spearman

F = len(EVIDENCE_FEATURES)


@pytest.fixture(autouse=True, scope="module")
def one_torch_thread():
    """Tiny batches: more threads only contend for the CPU the suite shares."""
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


def synthetic_observations(n: int, seed: int) -> Observations:
    """Errors whose scale grows with fb_error_px and falls with gradient_snr, as on the simulator."""
    rng = np.random.default_rng(seed)
    ev = np.abs(rng.normal(1.0, 1.0, size=(n, F))).astype(np.float32)
    ev[:, EVIDENCE_FEATURES.index("gradient_snr")] *= 20
    sigma = 0.3 + 2.0 * ev[:, EVIDENCE_FEATURES.index("fb_error_px")] + 5.0 / (1.0 + ev[:, EVIDENCE_FEATURES.index("gradient_snr")])
    e = rng.standard_t(4, size=(n, 2)) * sigma[:, None]
    z = np.zeros(n, dtype=np.int64)
    return Observations(ev, (e**2).mean(1), np.full(n, 2, np.int64), np.ones(n, np.float32), z, z)


def test_training_lowers_the_held_out_nll_and_ranks_errors():
    train, val = synthetic_observations(4000, 1), synthetic_observations(2000, 2)
    o = TrainOptions(epochs=15, batch_size=512, lr=1e-2, seed=3)
    before = ReliabilityNet(hidden=o.hidden, w_min=o.w_min, sigma_ref_px=o.sigma_ref_px)
    model, log = fit(train, val, o)
    assert log[-1]["val_nll"] < log[0]["val_nll"] < evaluate_nll(before, val, o.nu)
    rho = spearman(learned_weight(model, val.evidence), np.sqrt(val.err2_px2))
    assert rho < -0.4, rho  # bigger predicted error -> lower weight


def test_training_is_deterministic_given_the_seed():
    data = synthetic_observations(1000, 5)
    o = TrainOptions(epochs=3, batch_size=256, seed=11)
    a, _ = fit(data, None, o)
    b, _ = fit(data, None, o)
    for (ka, va), (kb, vb) in zip(a.state_dict().items(), b.state_dict().items()):
        assert ka == kb and torch.equal(va, vb), ka


def test_weight_is_the_clamped_inverse_variance():
    model = ReliabilityNet(w_min=0.1, sigma_ref_px=1.0)
    x = torch.rand(50, F) * 5
    w = model(x)[:, 0]
    expected = torch.exp(-model.log_variance(x)[:, 0]).clamp(0.1, 1.0)
    assert torch.allclose(w, expected)


def test_replay_buffer_draws_the_tail_more_often_and_its_weights_undo_it(tmp_path):
    obs = synthetic_observations(20000, 12)
    replay = ObservationReplay(30000, alpha=1.0, batch_size=4096, seed=2, scratch_dir=tmp_path / "replay")
    replay.add(obs)
    assert len(replay) == len(obs)
    drawn, weights = [], []
    for _ in range(20):
        _, e2, _, iw = replay.sample()
        drawn.append(e2)
        weights.append(iw)
    e2, iw = torch.cat(drawn).double(), torch.cat(weights).double()
    e_all = np.sqrt(obs.err2_px2)
    # Drawn with P ~ 1 + |e|: the mean |e| of the draws is above the data's ...
    assert float(e2.sqrt().mean()) > 1.3 * e_all.mean()
    # ... and the importance-weighted mean is the data's again.
    assert float((iw * e2.sqrt()).sum() / iw.sum()) == pytest.approx(e_all.mean(), rel=0.05)


def test_weight_scale_gives_the_typical_observation_the_hand_made_weight():
    train = synthetic_observations(3000, 13)
    model, _ = fit(train, None, TrainOptions(epochs=3, batch_size=512, seed=4))
    runs = []
    for k, w_typical in enumerate((0.2, 0.3)):
        o = synthetic_observations(2000, 20 + k)
        runs.append(Observations(o.evidence, o.err2_px2, o.n_axes, np.full(len(o), w_typical, np.float32), o.t_ns, o.track_id))
    sigma_ref = calibrate_weight_scale(model, runs)
    assert sigma_ref == pytest.approx(float(torch.exp(0.5 * model.log_var_ref)))
    medians = [float(np.median(learned_weight(model, o.evidence))) for o in runs]
    # One scale for all runs: their geometric mean typical weight is the hand-made one's.
    assert np.sqrt(medians[0] * medians[1]) == pytest.approx(np.sqrt(0.2 * 0.3), rel=0.1)


@pytest.fixture(scope="module")
def trained_onnx(tmp_path_factory):
    model, _ = fit(synthetic_observations(2000, 7), None, TrainOptions(epochs=3, batch_size=512, seed=1))
    path = tmp_path_factory.mktemp("rel") / "reliability.onnx"
    export_reliability_net(model, path, "test", trained_on={"scenes": ["synthetic"]})
    return model, path


def test_onnx_export_matches_torch_and_carries_the_contract(trained_onnx):
    model, path = trained_onnx
    x = synthetic_observations(300, 9).evidence
    (y_ort,) = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"]).run(None, {INPUT_NAME: x})
    np.testing.assert_allclose(y_ort[:, 0], learned_weight(model, x), atol=1e-5, rtol=1e-5)
    extra = read_contract(path)["extra"]
    assert extra["evidence_features"] == list(EVIDENCE_FEATURES)
    assert extra["trained_on"] == {"scenes": ["synthetic"]} and extra["sigma_ref_px"] == 1.0


def test_cpp_learned_weight_matches_onnxruntime_python(trained_onnx):
    from hybrid_vio.runtime import native

    model, path = trained_onnx
    x = synthetic_observations(257, 10).evidence
    (y_ort,) = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"]).run(None, {INPUT_NAME: x})
    w_cpp = native.LearnedWeight(str(path)).weights(x)
    np.testing.assert_allclose(w_cpp, y_ort[:, 0], atol=1e-5, rtol=1e-5)
    np.testing.assert_allclose(w_cpp, learned_weight(model, x), atol=1e-5, rtol=1e-5)
    assert native.LearnedWeight(str(path)).weights(np.zeros((0, F), np.float32)).shape == (0,)


def _with_contract(src, dst, **changes):
    c = read_contract(src)
    c.update(changes)
    dst.write_bytes(src.read_bytes())
    attach_contract(
        dst,
        ModelContract(
            model_kind=c["model_kind"],
            model_version=c["model_version"],
            inputs=[TensorSpec(**t) for t in c["inputs"]],
            outputs=[TensorSpec(**t) for t in c["outputs"]],
            extra=c["extra"],
        ),
    )


def test_cpp_refuses_a_model_whose_feature_list_differs(trained_onnx, tmp_path):
    from hybrid_vio.runtime import native

    _, path = trained_onnx
    extra = dict(read_contract(path)["extra"])
    extra["evidence_features"] = list(reversed(EVIDENCE_FEATURES))
    bad = tmp_path / "swapped.onnx"
    _with_contract(path, bad, extra=extra)
    with pytest.raises(ModelError, match=r"swapped.onnx: contract field 'extra.evidence_features' is \[patch_saturation"):
        native.LearnedWeight(str(bad))
    del extra["evidence_features"]
    _with_contract(path, bad, extra=extra)
    with pytest.raises(ModelError, match="'extra.evidence_features' is missing"):
        native.LearnedWeight(str(bad))


def test_cpp_refuses_a_model_of_another_kind(trained_onnx, tmp_path):
    from hybrid_vio.runtime import native

    _, path = trained_onnx
    bad = tmp_path / "kind.onnx"
    _with_contract(path, bad, model_kind="detector")
    with pytest.raises(ModelError, match="model_kind' is 'detector', expected 'reliability_net'"):
        native.LearnedWeight(str(bad))


def test_run_with_a_mismatched_model_exits_4(trained_onnx, euroc_micro, repo_root, tmp_path, capsys):
    from hybrid_vio.cli.main import main

    _, path = trained_onnx
    extra = dict(read_contract(path)["extra"])
    extra["evidence_features"] = list(EVIDENCE_FEATURES[:-1]) + ["image_noise"]
    bad = tmp_path / "other_features.onnx"
    _with_contract(path, bad, extra=extra)
    code = main(
        [
            "run",
            "--seq",
            str(euroc_micro),
            "--config",
            str(repo_root / "configs/runtime/euroc.yaml"),
            "--out",
            str(tmp_path / "run"),
            "--set",
            "estimator.weight_mode=learned",
            "--set",
            f"inference.reliability_model={bad}",
        ]
    )
    assert code == 4
    assert "extra.evidence_features" in capsys.readouterr().err


def test_reference_rows_first_ray_or_a_window_back():
    # Two tracks interleaved in time (rows in time order, as features.csv): 7 at t 0..4, 9 at t 1..3.
    ids = np.array([7, 7, 9, 7, 9, 7, 9, 7])
    t = np.array([0, 1, 1, 2, 2, 3, 3, 4])
    ref, first = reference_rows(ids, t, 0)
    assert first.tolist() == [True, False, True, False, False, False, False, False]
    assert ref.tolist() == [0, 0, 2, 0, 2, 0, 2, 0]
    ref, _ = reference_rows(ids, t, 2)  # two frames back, the first while the track is younger
    assert ref.tolist() == [0, 0, 2, 0, 2, 1, 2, 3]


def test_landmark_points_average_the_track_within_the_window():
    # Track 7 at t 0..3 with seabed x 0, 2, 4 and an edge (NaN) last; track 9 interleaved, one known point.
    ids = np.array([7, 9, 7, 9, 7, 7])
    t = np.array([0, 0, 1, 1, 2, 3])
    x = np.array([0.0, 10.0, 2.0, np.nan, 4.0, np.nan])
    seabed = np.stack([x, np.zeros(6), np.ones(6)], axis=1)
    near = landmark_points(ids, t, seabed, 1)  # the observation and one either side
    assert near[[0, 2, 4], 0].tolist() == [1.0, 2.0, 3.0]
    assert np.isnan(near[5, 0])  # only one known point in its window: no landmark
    assert np.isnan(near[1]).all() and np.isnan(near[3]).all()  # track 9 knows one point
    whole = landmark_points(ids, t, seabed, 0)
    assert whole[[0, 2, 4, 5], 0].tolist() == [2.0, 2.0, 2.0, 2.0]
    assert whole[[0, 2, 4, 5], 2].tolist() == [1.0, 1.0, 1.0, 1.0]
    shuffled = np.array([5, 3, 0, 4, 1, 2])  # row order must not matter
    assert np.allclose(landmark_points(ids[shuffled], t[shuffled], seabed[shuffled], 1), near[shuffled], equal_nan=True)


def test_depth_lookup_refuses_edges_and_holes():
    depth = np.full((10, 10), 2.0, dtype=np.float32)
    assert depth_at(depth, 4.3, 5.6) == pytest.approx(2.0)
    depth[5, 5] = 1.0  # an animal's edge
    assert np.isnan(depth_at(depth, 4.5, 4.5))
    depth[5, 5] = np.nan
    assert np.isnan(depth_at(depth, 5.2, 5.2))
    assert np.isnan(depth_at(depth, 9.5, 1.0))  # the bilinear 2x2 leaves the image


def test_export_cli_rescales_sigma_ref(trained_onnx, tmp_path):
    from hybrid_vio.cli.main import main

    model, _ = trained_onnx
    ckpt = tmp_path / "m.pt"
    torch.save(model.state_dict(), ckpt)
    out = tmp_path / "double.onnx"
    assert main(["export", "reliability", "--checkpoint", str(ckpt), "--sigma-ref-px", "2", "--out", str(out)]) == 0
    assert read_contract(out)["extra"]["sigma_ref_px"] == 2.0
    x = synthetic_observations(200, 4).evidence
    (w_two,) = ort.InferenceSession(str(out), providers=["CPUExecutionProvider"]).run(None, {INPUT_NAME: x})
    w_one = learned_weight(model, x)
    free = (w_one > model.w_min) & (w_one < 0.25)  # neither result clamped
    assert free.any()
    np.testing.assert_allclose(w_two[free, 0], 4.0 * w_one[free], rtol=1e-5)
    assert main(["export", "reliability", "--checkpoint", str(ckpt), "--sigma-ref-px", "-1", "--out", str(tmp_path / "bad.onnx")]) == 1


def test_train_config_refuses_a_bad_scene_repeat(tmp_path):
    from hybrid_vio.config import load_config
    from reliability_net.config import ReliabilityTrainConfig

    good = tmp_path / "good.yaml"
    good.write_text("scenes: [harbor_turbid, blackout]\nscene_repeats: {harbor_turbid: 4}\n")
    assert load_config(good, ReliabilityTrainConfig).scene_repeats == {"harbor_turbid": 4}
    for bad in ("{tank_survey: 2}", "{harbor_turbid: 0}"):  # not a training scene; no copy
        path = tmp_path / "bad.yaml"
        path.write_text(f"scenes: [harbor_turbid, blackout]\nscene_repeats: {bad}\n")
        with pytest.raises(ConfigError, match="scene_repeats"):
            load_config(path, ReliabilityTrainConfig)


def test_train_config_truth_kind_is_checked_and_typed(tmp_path):
    from hybrid_vio.config import load_config
    from reliability_net.config import ReliabilityTrainConfig
    from reliability_net.dataset import Truth, TruthKind

    good = tmp_path / "good.yaml"
    good.write_text("truth_kind: landmark\ntruth_window_frames: 20\n")
    assert load_config(good, ReliabilityTrainConfig).truth == Truth(TruthKind.LANDMARK, 20)
    assert Truth(TruthKind.LANDMARK, 20).tag() == "_lm20" and Truth().tag() == ""  # cached files differ per truth
    bad = tmp_path / "bad.yaml"
    bad.write_text("truth_kind: median\n")
    with pytest.raises(ConfigError, match="truth_kind"):
        load_config(bad, ReliabilityTrainConfig)


def test_train_config_executor_is_checked(tmp_path):
    from hybrid_vio.config import load_config
    from reliability_net.config import ReliabilityTrainConfig

    good = tmp_path / "good.yaml"
    good.write_text("executor: ray\naddress: ray://head:10001\n")
    cfg = load_config(good, ReliabilityTrainConfig)
    assert (cfg.executor, cfg.address) == ("ray", "ray://head:10001")
    for bad, key in (("executor: dask\n", "executor"), ("address: ray://head:10001\n", "address")):  # address needs ray
        path = tmp_path / "bad.yaml"
        path.write_text(bad)
        with pytest.raises(ConfigError, match=key):
            load_config(path, ReliabilityTrainConfig)
