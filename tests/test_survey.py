"""``hvio survey`` end to end on a tiny simulated survey, its report's sections, bad input, the
all-or-nothing output folder, and the report opened in a real headless Chromium."""

from __future__ import annotations

import csv
import json
import re
from pathlib import Path

import pytest

from hybrid_vio.cli.main import main
from hybrid_vio.report import browser as chromium

SECTIONS = ("overview", "trajectory", "accuracy", "health", "loops", "census", "detections", "specimens", "files", "provenance")


@pytest.fixture(scope="module")
def tiny_seq(tmp_path_factory) -> Path:
    """4 s of the tank survey at 0.35 scale (224 x 168 px): seconds to render and run."""
    from hybrid_vio.sim.config import load_scene
    from hybrid_vio.sim.simulate import simulate

    root = tmp_path_factory.mktemp("survey_seq")
    simulate(load_scene("tank_survey"), seed=2, out_dir=root / "seq", duration_s=4.0, render_scale=0.35, write_depth=False, workers=1)
    return root / "seq"


@pytest.fixture(scope="module")
def survey_dir(tiny_seq, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("survey_out") / "report"
    config = Path(__file__).resolve().parents[1] / "configs" / "runtime" / "tank_survey.yaml"
    assert (
        main(
            [
                "survey",
                "--seq",
                str(tiny_seq),
                "--config",
                str(config),
                "--out",
                str(out),
                "--no-mcap",
                "--reconstruct",
                "1",
                "--reconstruct-budget-s",
                "3",
                "-q",
            ]
        )
        == 0
    )
    return out


def _config(repo_root: Path) -> str:
    return str(repo_root / "configs" / "runtime" / "tank_survey.yaml")


def test_survey_writes_the_report_and_its_files(survey_dir):
    for name in (
        "report.html",
        "report.md",
        "survey.json",
        "run/run.json",
        "run/trajectory.tum",
        "figures/trajectory.png",
        "figures/accuracy.png",
        "figures/detections/detections.csv",
    ):
        assert (survey_dir / name).is_file(), name
    assert (survey_dir / "census.csv").read_text().startswith("species,count,coverage_area_m2,density_per_m2")
    html = (survey_dir / "report.html").read_text()
    for sid in SECTIONS:
        assert f'<section id="{sid}"' in html, sid
    # self-contained: every image is embedded, nothing is fetched
    srcs = re.findall(r'<img src="([^"]{0,30})', html)
    assert srcs and all(s.startswith("data:image/png;base64,") for s in srcs)
    assert not re.search(r'(src|href)="(https?:)?//', html)
    assert "<link" not in html


def test_report_numbers_are_those_of_the_individual_commands(survey_dir, tiny_seq, tmp_path, capsys):
    info = json.loads((survey_dir / "survey.json").read_text())
    run = json.loads((survey_dir / "run" / "run.json").read_text())
    assert info["health"]["status"] == run["status"] == "ok"
    assert info["health"]["frames"] == run["counts"]["frames"] and info["health"]["keyframes"] == run["counts"]["keyframes"]
    assert info["health"]["realtime_factor"] == pytest.approx(run["timing"]["realtime_factor"])
    out = tmp_path / "ev.json"
    assert main(["eval", "traj", "--est", str(survey_dir / "run" / "trajectory.tum"), "--gt", str(tiny_seq), "--json", str(out)]) == 0
    ev = json.loads(out.read_text())
    acc = info["accuracy"]
    assert acc["ate_rmse_m"] == pytest.approx(ev["ate_trans_m"]["rmse"], rel=1e-12)
    assert acc["matched_poses"] == ev["poses"]["matched"]
    assert [r[1] for r in acc["rpe"]] == pytest.approx([r["trans_m"]["rmse"] for r in ev["rpe"]], rel=1e-12)
    assert acc["ate_rmse_m"] < 0.2  # the estimator follows a 4-s stereo survey to centimetres, not metres


def test_detection_counts_agree_with_the_csv_and_the_keyframes(survey_dir):
    info = json.loads((survey_dir / "survey.json").read_text())
    d = info["detections"]
    with open(survey_dir / d["csv_file"]) as f:
        rows = list(csv.DictReader(f))
    kf = [ln for ln in (survey_dir / "run" / "keyframes.tum").read_text().splitlines() if not ln.startswith("#")]
    assert len(rows) == d["frames_examined"] == len(kf) > 0
    for species, n in zip(d["species"], d["detections_per_species"]):
        assert sum(int(r[f"{species}_detections"]) for r in rows) == n
    assert sum(d["detections_per_species"]) > 0  # the simulated tank has animals in view
    assert d["truth"] is not None and sum(d["truth"]["visible_per_species"]) > 0
    assert 0 < len(d["examples"]) <= 6
    for e in d["examples"]:
        assert (survey_dir / e["image"]["file"]).is_file()


def test_stages_say_whether_they_ran(survey_dir):
    html = (survey_dir / "report.html").read_text()
    md = (survey_dir / "report.md").read_text()
    assert "<strong>loop closure: not run.</strong>" in html and "loop.enabled" in html  # off in tank_survey
    assert "**loop closure: not run.**" in md
    census = html[html.index('<section id="census"') : html.index('<section id="detections"')]
    assert 'id="census-table"' in census and "Table 2" in census  # the census ran (tank_survey config)
    specimens = html[html.index('<section id="specimens"') : html.index('<section id="files"')]
    assert 'id="specimens-table"' in specimens  # --reconstruct 1: the census animal seen most often
    rows = json.loads((survey_dir / "survey.json").read_text())["specimens"]["rows"]
    assert len(rows) == 1 and rows[0]["observations"] > 0
    assert rows[0]["psnr_db"] is not None or rows[0]["note"]  # rebuilt, or the reason why not
    assert "not a census" in html


def test_missing_sequence_is_a_clear_input_error(tmp_path, repo_root, capsys):
    out = tmp_path / "out"
    assert main(["survey", "--seq", str(tmp_path / "nope"), "--config", _config(repo_root), "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert str(tmp_path / "nope") in err and "--seq" in err and "Traceback" not in err
    assert not out.exists()


def test_bad_config_exits_3_before_running(tiny_seq, tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\nestimator:\n  huber_kk: 1.0\n")  # a typo: every key is checked
    out = tmp_path / "out"
    assert main(["survey", "--seq", str(tiny_seq), "--config", str(bad), "--out", str(out)]) == 3
    assert "huber_kk" in capsys.readouterr().err
    assert not out.exists()


def test_a_failing_stage_leaves_nothing_in_dir(tiny_seq, tmp_path, repo_root, monkeypatch, capsys):
    from hybrid_vio.errors import ModelError
    from hybrid_vio.report import detections

    def broken(*a, **k):
        raise ModelError("uodd_detector.onnx: broken on purpose")

    monkeypatch.setattr(detections, "detect_keyframes", broken)
    out = tmp_path / "out"
    out.mkdir()
    (out / "survey.json").write_text("{}")  # an earlier survey: kept whole when the new one fails
    code = main(["survey", "--seq", str(tiny_seq), "--config", _config(repo_root), "--out", str(out), "--no-mcap", "-q"])
    assert code == 4 and "broken on purpose" in capsys.readouterr().err
    assert sorted(p.name for p in out.iterdir()) == ["survey.json"]
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []  # no staging folder left


def test_a_foreign_non_empty_dir_is_refused(tiny_seq, tmp_path, repo_root, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    assert main(["survey", "--seq", str(tiny_seq), "--config", _config(repo_root), "--out", str(out)]) == 1
    assert "--overwrite" in capsys.readouterr().err
    assert (out / "notes.txt").read_text() == "mine"


def test_report_renders_in_headless_chromium(survey_dir, tmp_path):
    dom, console = chromium.dump_dom(survey_dir / "report.html")
    assert console == [], console  # no script error, no failed load
    for sid in SECTIONS:
        assert f'id="{sid}"' in dom, sid
    total = int(re.search(r'data-images-total="(\d+)"', dom).group(1))
    loaded = int(re.search(r'data-images-loaded="(\d+)"', dom).group(1))
    info = json.loads((survey_dir / "survey.json").read_text())
    census_map = 1 if (info["census"] or {}).get("figure") else 0  # docs/census.md: the density map
    assert total == loaded == 2 + len(info["detections"]["examples"]) + census_map  # trajectory, accuracy, examples
    table = re.search(r'<table id="detections-table">.*?</table>', dom, re.S).group(0)
    for species, n in zip(info["detections"]["species"], info["detections"]["detections_per_species"]):
        assert re.search(rf"<td>{species}</td><td>{n}</td>", table), (species, n)
    png = tmp_path / "report.png"
    assert chromium.screenshot(survey_dir / "report.html", png) == []
    assert chromium.ink_fraction(png) > 0.2  # header, tables and figures, not a blank page


def test_the_browser_checks_can_fail(tmp_path):
    """Controls: a blank page has no ink, a broken image is counted as not loaded, a script error
    is reported on the console."""
    blank = tmp_path / "blank.html"
    blank.write_text("<!DOCTYPE html><html><body></body></html>")
    png = tmp_path / "blank.png"
    chromium.screenshot(blank, png, 400, 300)
    assert chromium.ink_fraction(png) < 0.01
    from hybrid_vio.report.render import CHECK_SCRIPT

    broken = tmp_path / "broken.html"
    broken.write_text(
        f'<html><body><img src="data:image/png;base64,AAAA"><script>{CHECK_SCRIPT}</script>'
        "<script>undefinedFunction();</script></body></html>"
    )
    dom, console = chromium.dump_dom(broken)
    assert 'data-images-loaded="0"' in dom and 'data-images-total="1"' in dom
    assert any("undefinedFunction" in line for line in console)


def test_demo_is_the_survey_on_its_built_in_example(tmp_path, monkeypatch, capsys):
    """The demo's wiring on a 3-s cut of its scene (the real one runs 30 s): the survey's report
    inside the demo folder, its numbers in demo.json, the tables and the path printed last."""
    from hybrid_vio.cli import demo_cmd

    monkeypatch.setattr(demo_cmd, "DEMO_DURATION_S", 3.0)
    monkeypatch.setattr(demo_cmd, "DEMO_RENDER_SCALE", 0.3)
    out = tmp_path / "demo"
    assert main(["demo", "--out", str(out), "-q"]) == 0
    stdout = capsys.readouterr().out
    summary = json.loads((out / "demo.json").read_text())
    survey = json.loads((out / "survey" / "survey.json").read_text())
    assert summary["survey"]["report"] == str(out / "survey" / "report.html") and (out / "survey" / "report.html").is_file()
    assert summary["survey"]["ate_rmse_m"] == pytest.approx(survey["accuracy"]["ate_rmse_m"], abs=1e-4)
    assert summary["simulate"]["frames"] == survey["health"]["frames"] == 60
    tail = stdout[stdout.index("run status") :]
    assert "species" in tail and "detections" in tail and f"report: {(out / 'survey' / 'report.html').resolve()}" in tail


def test_an_mcap_recording_needs_no_conversion_and_gives_the_same_report(survey_dir, tiny_seq, tmp_path, repo_root):
    """The survey streams an MCAP into the same C++ run: the same trajectory error and detections
    as on the ASL folder it was converted from (the simulator's boxes are ASL-only)."""
    mcap = tmp_path / "seq.mcap"
    assert main(["convert", str(tiny_seq), str(mcap), "--to", "mcap", "-q"]) == 0
    out = tmp_path / "report"
    assert main(["survey", "--seq", str(mcap), "--config", _config(repo_root), "--out", str(out), "--no-mcap", "-q"]) == 0
    asl = json.loads((survey_dir / "survey.json").read_text())
    got = json.loads((out / "survey.json").read_text())
    assert got["meta"]["source_format"] == "mcap"
    assert got["accuracy"]["ate_rmse_m"] == pytest.approx(asl["accuracy"]["ate_rmse_m"], rel=1e-6)
    assert got["detections"]["detections_per_species"] == asl["detections"]["detections_per_species"]
    assert got["detections"]["truth"] is None


def test_a_failed_run_still_gets_its_report_and_exits_5(tiny_seq, tmp_path, repo_root, capsys):
    out = tmp_path / "report"
    code = main(
        ["survey", "--seq", str(tiny_seq), "--config", _config(repo_root), "--out", str(out), "--max-duration-s", "0.1", "--no-mcap", "-q"]
    )  # 3 frames: the estimator cannot start
    assert code == 5 and "never initialised" in capsys.readouterr().err
    info = json.loads((out / "survey.json").read_text())
    assert info["health"]["status"] == "failed" and info["health"]["reasons"]
    html = (out / "report.html").read_text()
    assert "never initialised" in html and 'data-status="failed"' in html
    for what in ("ground-truth evaluation", "trajectory plot", "detector"):
        assert f"<strong>{what}: not run.</strong>" in html, what


def test_census_errors_are_those_of_hvio_eval_census(survey_dir, tiny_seq, tmp_path):
    info = json.loads((survey_dir / "survey.json").read_text())
    out = tmp_path / "census_eval.json"
    assert main(["eval", "census", "--run", str(survey_dir / "run"), "--gt", str(tiny_seq), "--json", str(out)]) == 0
    ev = json.loads(out.read_text())
    truth = info["census"]["truth"]
    assert truth is not None and truth["species"] == ev["species"]
    assert truth["position_rmse_m"] == ev["position_rmse_m"]
    assert 'id="census-truth"' in (survey_dir / "report.html").read_text()
