"""Animals wearing real UODD instances (hybrid_vio.sim.appearance): the pick is deterministic
per seed, the map's colours are those of its box in the real image, a render shows them, and
without the data the simulator says so and keeps the procedural texture."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from hybrid_vio.errors import InputError
from hybrid_vio.sim import appearance as ap
from hybrid_vio.sim.animals import Animal

FLOOR = np.array([0.3, 0.3, 0.3])


def _animals(n: int) -> list[Animal]:
    cls = ("sea_cucumber", "sea_urchin", "scallop", "starfish")
    return [Animal(i, cls[i % 4], np.eye(4), np.array([0.06, 0.05, 0.02]), (0.5,) * 3, (0.2,) * 3) for i in range(n)]


@pytest.fixture
def uodd(shared_data, monkeypatch, tmp_path):
    root = shared_data / "uodd"
    if not (root / "annotations" / "instances_train.json").is_file():
        pytest.skip(f"UODD not found at {root}")
    monkeypatch.setenv("HVIO_SHARED_DATA", str(shared_data))
    monkeypatch.setenv("HVIO_CACHE", str(tmp_path))  # segment afresh: the cache is not what is tested
    return root


def test_pick_is_deterministic_per_seed_and_starfish_stay_procedural(uodd):
    animals = _animals(8)
    a1, i1, w1 = ap.animal_appearances(animals, 3, FLOOR)
    a2, i2, w2 = ap.animal_appearances(animals, 3, FLOOR)  # second time from the cache
    _, _, w3 = ap.animal_appearances(animals, 4, FLOOR)
    assert list(i1) == [0, 1, 2, -1, 3, 4, 5, -1] and w1[3] is None and w1[7] is None
    np.testing.assert_array_equal(a1, a2)
    assert [w.ann_id for w in w1 if w] == [w.ann_id for w in w2 if w]
    assert [w.ann_id for w in w1 if w] != [w.ann_id for w in w3 if w]
    assert a1.shape == (6, ap.MAP_N, ap.MAP_N, 6) and np.isfinite(a1).all()
    h = a1[..., 3]
    assert ((h > 0).mean(axis=(1, 2)) > 0.3).all() and ((h == 0).mean(axis=(1, 2)) > 0.02).all()  # silhouettes


def test_map_colours_are_those_of_its_box(uodd):
    """The chromaticity of a map (inside its silhouette) follows that of its own box in the
    real image (read here independently), more closely than another instance's box."""
    pool = ap.train_instances(uodd)["scallop"]
    insts = pool[:10]

    def box_chroma(inst):
        img = cv2.imread(str(uodd / "train" / inst.file_name))[..., ::-1].astype(np.float64) / 255
        x, y, w, h = (int(v) for v in inst.bbox_xywh)
        c = img[y + h // 4 : y + 3 * h // 4, x + w // 4 : x + 3 * w // 4].reshape(-1, 3).mean(0)
        return c / c.sum()

    def map_chroma(inst):
        seg = ap.segment_instance(uodd, inst)
        s = seg["signal"][seg["mask"] > 0].mean(0)  # the veil-free colour on the silhouette
        return s / s.sum()

    box = np.array([box_chroma(i) for i in insts])
    mp = np.array([map_chroma(i) for i in insts])
    # rank correlation of the green share across instances: the maps keep who is greener
    gb, gm = box[:, 1].argsort().argsort(), mp[:, 1].argsort().argsort()
    assert np.corrcoef(gb, gm)[0, 1] > 0.7


def test_without_the_data_the_animals_stay_procedural(monkeypatch, tmp_path, capsys):
    monkeypatch.setenv("HVIO_SHARED_DATA", str(tmp_path / "nowhere"))
    monkeypatch.setattr(ap, "_warned", False)
    atlas, index, worn = ap.animal_appearances(_animals(4), 1, FLOOR)
    assert len(atlas) == 0 and list(index) == [-1] * 4 and worn == [None] * 4
    assert "UODD not found at" in capsys.readouterr().err


def test_true_radiance_pngs_are_the_frame_without_the_water(monkeypatch, tmp_path):
    """hybrid_vio.sim.truth: the PNG of a chosen frame is written where the docs say, has the
    recorded frame's size, and without the turbid water's veil it is darker and has more
    contrast."""
    from hybrid_vio.sim.config import load_scene
    from hybrid_vio.sim.simulate import build_world, camera_offsets_ns, render_frame, scaled_scene
    from hybrid_vio.sim.truth import write_true_radiance

    monkeypatch.setenv("HVIO_SHARED_DATA", str(tmp_path / "none"))  # procedural animals: quick
    world = build_world(scaled_scene(load_scene("harbor_turbid"), 0.25), 2, 4.0)
    offs = camera_offsets_ns(world)
    paths = write_true_radiance(world, tmp_path / "seq", 1000, offs, [3])
    assert [p.relative_to(tmp_path) for p in paths] == [Path(f"seq/mav0/cam0/true_radiance/{1000 + offs[3]}.png")]
    clear = cv2.imread(str(paths[0]), cv2.IMREAD_UNCHANGED)
    recorded = render_frame(world, offs[3] * 1e-9, 3)[0][0]
    assert clear.shape == recorded.shape
    assert clear.astype(float).std() > 1.2 * recorded.astype(float).std()
    assert clear.mean() < 0.8 * recorded.mean()
    with pytest.raises(InputError, match="true radiance frame 99 outside"):
        write_true_radiance(world, tmp_path / "seq", 1000, offs[:5], [99])
