"""Place recognition's vocabulary (issue 19, docs/loop_closure.md): ``hvio train vocabulary``
trains on image folders with the loop thread's own ORB and tree, writes its provenance, scores
a place seen again above other places, and a damaged file is refused naming the field."""

from __future__ import annotations

import hashlib
import json

import cv2
import numpy as np
import pytest

from hybrid_vio.cli.main import main


def _floor(seed: int, size: int = 1000) -> np.ndarray:
    """Stones and shells (ellipses of random grey) on a blurred ground."""
    rng = np.random.default_rng(seed)
    img = cv2.GaussianBlur(rng.normal(0.5, 0.15, (size, size)).astype(np.float32), (0, 0), 3.0)
    for _ in range(size * size // 4000):
        centre = (int(rng.integers(0, size)), int(rng.integers(0, size)))
        r = int(rng.integers(4, 25))
        axes = (r, max(1, int(r * rng.uniform(0.3, 1.0))))
        cv2.ellipse(img, centre, axes, float(rng.uniform(0, 180)), 0, 360, float(rng.uniform(0, 1)), -1)
    img = cv2.GaussianBlur(img, (0, 0), 1.0) + rng.normal(0, 0.03, (size, size)).astype(np.float32)
    return np.clip(img * 255, 0, 255).astype(np.uint8)


def _views(floor: np.ndarray, folder, offsets) -> list[str]:
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for i, (x, y) in enumerate(offsets):
        p = folder / f"{i:03d}.png"
        cv2.imwrite(str(p), floor[y : y + 300, x : x + 400])
        paths.append(str(p))
    return paths


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    root = tmp_path_factory.mktemp("vocabulary")
    _views(_floor(99), root / "train_a", [(40 * i, 20 * (i % 5)) for i in range(12)])
    _views(_floor(98), root / "train_b" / "nested", [(30 * i, 200 + 10 * i) for i in range(8)])
    out = root / "vocabulary.bow"
    code = main(
        ["train", "vocabulary", "--images", str(root / "train_a"), str(root / "train_b"), "--out", str(out), "--max-per-source", "10"]
    )
    assert code == 0
    return root, out


def test_training_writes_the_vocabulary_and_its_provenance(trained):
    from hybrid_vio.runtime import native

    _, out = trained
    prov = json.loads((out.parent / "vocabulary.bow.json").read_text())
    assert prov["sha256"] == hashlib.sha256(out.read_bytes()).hexdigest()
    assert [s["images_used"] for s in prov["sources"]] == [10, 8] and prov["sources"][0]["images_found"] == 12
    assert prov["params"]["branching"] == 10 and prov["vocabulary"]["training_images"] == 18
    assert native.describe_vocabulary(str(out)) == {k: v for k, v in prov["vocabulary"].items() if k != "descriptors"}
    assert 1000 < prov["vocabulary"]["words"] <= 10**4


def test_a_place_seen_again_scores_above_other_places(trained):
    from hybrid_vio.runtime import native

    root, out = trained
    floor = _floor(11)  # a floor the vocabulary never saw
    places = _views(floor, root / "places", [(0, 0), (450, 0), (0, 350), (450, 350), (150, 680)])
    rotated = cv2.warpAffine(floor, cv2.getRotationMatrix2D((660, 540), 8.0, 1.0), floor.shape[::-1])
    again = _views(rotated, root / "again", [(460, 359)])  # place 3, 10 x 9 px and 8 degrees off
    s = np.array(native.bow_scores(str(out), places + again))
    query = s[-1, :-1]
    assert int(np.argmax(query)) == 3, query
    assert query[3] > 1.3 * np.max(np.delete(query, 3)), query
    assert np.allclose(np.diag(s), 1.0, atol=1e-5) and np.allclose(s, s.T)


def test_a_damaged_vocabulary_is_refused_naming_the_field(trained, tmp_path, capsys):
    from hybrid_vio.errors import InputError
    from hybrid_vio.runtime import native

    _, out = trained
    cut = tmp_path / "cut.bow"
    cut.write_bytes(out.read_bytes()[:-5])
    with pytest.raises(InputError, match=r"cut\.bow: vocabulary field 'size'"):
        native.describe_vocabulary(str(cut))
    assert main(["train", "vocabulary", "--images", str(tmp_path / "none"), "--out", str(tmp_path / "v.bow")]) != 0
    assert "no such image or folder" in capsys.readouterr().err


def test_the_shipped_vocabulary_is_the_one_its_provenance_describes(repo_root):
    from hybrid_vio.runtime import native

    shipped = repo_root / "models" / "vocabulary" / "orb_k10_l4.bow"
    prov = json.loads((repo_root / "models" / "vocabulary" / "orb_k10_l4.bow.json").read_text())
    assert prov["sha256"] == hashlib.sha256(shipped.read_bytes()).hexdigest()
    described = native.describe_vocabulary(str(shipped))
    assert described == {k: v for k, v in prov["vocabulary"].items() if k != "descriptors"}
    assert described["words"] == 10_000 and described["training_images"] > 1000
