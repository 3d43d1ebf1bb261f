"""One function per report section, each fed by one typed result (results.py).

A stage that is not part of this build arrives as :class:`NotRun`; its section says so and
shows no number. The census (#21), loop closure (#19) and reconstruction (#22) replace their
``NotRun`` branch here with a table or figure of their own result type when they land.
"""

from __future__ import annotations

import math

from hybrid_vio.report.blocks import Gallery, Image, NotRunNote, Para, Section, Table
from hybrid_vio.report.results import AccuracyResult, DetectionResult, Figure, HealthResult, NotRun, SurveyMeta, SurveyReport


def _f(x: float, digits: int = 3) -> str:
    return "n/a" if x is None or (isinstance(x, float) and not math.isfinite(x)) else f"{x:.{digits}f}"


def section_overview(r: SurveyReport) -> Section:
    """What ran, what it found, what did not run: the first thing a reader sees."""
    h = r.health
    rows = [
        ("run status", h.status + (f" ({'; '.join(h.reasons)})" if h.reasons else "")),
        ("sequence", f"{r.meta.sequence} ({r.meta.source_format}, {r.meta.mode})"),
        ("duration", f"{_f(h.sequence_s, 1)} s of recording, {h.frames} frames, {h.keyframes} keyframes"),
        ("real-time factor", f"{_f(h.realtime_factor, 2)} (sequence time / wall time)"),
    ]
    if isinstance(r.accuracy, AccuracyResult):
        a = r.accuracy
        rows.append(
            ("ATE RMSE", f"{_f(a.ate_rmse_m, 3)} m ({_f(a.ate_percent_of_path, 2)} % of {_f(a.path_length_m, 1)} m, {a.alignment}-aligned)")
        )
    if isinstance(r.detections, DetectionResult):
        d = r.detections
        found = ", ".join(f"{s} {n}" for s, n in zip(d.species, d.detections_per_species))
        rows.append(("detections", f"{found} on {d.frames_examined} keyframes (detections, not animals)"))
    if not isinstance(r.census, NotRun):
        per = [row for row in r.census.rows if row.species != "all"]
        total = sum(row.count for row in per)
        rows.append(("census", f"{total} animals: " + ", ".join(f"{row.species} {row.count}" for row in per) + " (Table 2 below)"))
    missing = [
        name
        for name, v in (
            ("ground-truth evaluation", r.accuracy),
            ("detections", r.detections),
            ("census", r.census),
            ("loop closure", r.loops),
            ("specimen reconstruction", r.specimens),
        )
        if isinstance(v, NotRun)
    ]
    rows.append(("not run", ", ".join(missing) if missing else "nothing: every stage ran"))
    return Section("overview", "Overview", (Table((), tuple(rows), table_id="overview-table"),), status=h.status)


def section_trajectory(fig: Figure | NotRun) -> Section:
    if isinstance(fig, NotRun):
        return Section("trajectory", "Trajectory", (NotRunNote("trajectory plot", fig.reason),), "not run")
    return Section("trajectory", "Trajectory", (Image(fig),))


def section_accuracy(a: AccuracyResult | NotRun) -> Section:
    if isinstance(a, NotRun):
        return Section("accuracy", "Accuracy against ground truth", (NotRunNote("ground-truth evaluation", a.reason),), "not run")
    rows = [
        ("ATE translation", f"RMSE {_f(a.ate_rmse_m, 4)} m, mean {_f(a.ate_mean_m, 4)} m, max {_f(a.ate_max_m, 4)} m"),
        ("ATE / path length", f"{_f(a.ate_percent_of_path, 3)} % of {_f(a.path_length_m, 2)} m"),
        ("ATE rotation", f"RMSE {_f(a.ate_rot_rmse_deg, 3)} deg"),
        *((f"RPE per {label}", f"{_f(t, 4)} m, {_f(r, 3)} deg (RMSE)") for label, t, r in a.rpe),
        ("alignment", f"{a.alignment}, {a.matched_poses} matched poses"),
        ("ground truth", a.ground_truth),
    ]
    blocks = [
        Table(("metric", "value"), tuple(rows), table_id="accuracy-table"),
        *((Image(a.figure),) if a.figure else ()),
        Para(
            "The same numbers as `hvio eval traj --est RUN/trajectory.tum --gt SEQ` with its defaults "
            "(evo's conventions, docs/evaluation.md)."
        ),
    ]
    blocks += [Para(f"warning: {w}") for w in a.warnings]
    return Section("accuracy", "Accuracy against ground truth", tuple(blocks))


def section_health(h: HealthResult) -> Section:
    rows = [
        ("status", h.status),
        ("reasons", "; ".join(h.reasons) or "none"),
        ("frames / initialised / keyframes", f"{h.frames} / {h.initialised_frames} / {h.keyframes}"),
        ("re-initialisations", str(h.reinitialisations)),
        ("segments (world frames)", str(h.segments)),
        ("gaps (IMU + visual)", str(h.gaps)),
        ("longest visual gap", f"{_f(h.visual_gap_s, 2)} s"),
        ("divergences", str(h.divergences)),
        ("missing images", str(h.missing_images)),
        ("real-time factor (wall / CPU)", f"{_f(h.realtime_factor, 2)} / {_f(h.realtime_factor_cpu, 2)}"),
        ("time per frame (median / p99)", f"{_f(h.total_ms_median, 1)} / {_f(h.total_ms_p99, 1)} ms"),
        ("wall time", f"{_f(h.wall_s, 1)} s for {_f(h.sequence_s, 1)} s of recording"),
    ]
    blocks = [Table((), tuple(rows), table_id="health-table")]
    if h.event_counts:
        blocks.append(
            Table(
                ("event", "count"),
                tuple((k, str(n)) for k, n in h.event_counts),
                table_id="events-table",
                caption="events of the run (run.json events)",
            )
        )
    blocks += [Para(f"warning: {w}") for w in h.warnings]
    return Section("health", "Run health", tuple(blocks), status=h.status)


def section_loops(loops) -> Section:
    """Loop closure's counts from run.json (report/loops.py, docs/loop_closure.md)."""
    if isinstance(loops, NotRun):
        return Section("loops", "Loop closure", (NotRunNote("loop closure", loops.reason),), "not run")
    rows = tuple((k.replace("_", " "), str(v)) for k, v in loops.counts)
    rows += (
        ("thread CPU", f"{loops.thread_cpu_s:.2f} s over {loops.segments} segment(s)"),
        ("corrected trajectory", "trajectory_optimised.tum" if loops.corrected_trajectory else "not written"),
    )
    return Section("loops", "Loop closure", (Table((), rows, table_id="loops-table"),))


def section_census(census) -> Section:
    """The paper's Table 2 (count, coverage area, density, density centre per species), the
    density map and the densest sub-regions (report/census.py, docs/census.md)."""
    if isinstance(census, NotRun):
        return Section("census", "Census (Table 2, density map, sub-regions)", (NotRunNote("census", census.reason),), "not run")
    rows = tuple(
        (
            r.species,
            str(r.count),
            _f(r.coverage_area_m2, 1),
            _f(r.density_per_m2, 3),
            f"({r.centre_xy_m[0]:.2f}, {r.centre_xy_m[1]:.2f})" if r.centre_xy_m else "-",
        )
        for r in census.rows
    )
    blocks = [
        Table(
            ("species", "count", "coverage area m²", "density ind/m²", "density centre x, y m"),
            rows,
            table_id="census-table",
            caption=f"Table 2: the census ({census.source}; positions in the frame of {census.world_frame}); {census.csv_file}",
        )
    ]
    if census.figure:
        blocks.append(Image(census.figure))
    cells = tuple((f"({x:.1f}, {y:.1f})", _f(a, 2), str(n), _f(d, 3)) for x, y, a, n, d in census.densest_cells)
    blocks.append(
        Table(
            ("cell corner x, y m", "covered m²", "animals", "density ind/m²"),
            cells,
            table_id="census-grid",
            caption=f"the densest sub-regions of {census.grid_cell_m:g} m",
        )
    )
    if census.truth is not None:
        blocks.append(census_truth_table(census.truth))
    return Section("census", "Census (Table 2, density map, sub-regions)", tuple(blocks))


def census_truth_table(t: dict) -> Table:
    """`hvio eval census` against the recording's true animals (those the camera saw)."""
    rows = tuple(
        (
            name,
            str(s["true"]),
            str(s["counted"]),
            str(s["matched"]),
            str(s["double_counts"]),
            str(s["misses"]),
            str(s["false_positives"]),
            "-" if s["count_error_pct"] is None else f"{s['count_error_pct']:+.1f}",
        )
        for name, s in t["species"].items()
    )
    rmse = "-" if t["position_rmse_m"] is None else f"{t['position_rmse_m']:.3f} m"
    off = "-" if t["density_centre_offset_m"] is None else f"{t['density_centre_offset_m']:.2f} m"
    return Table(
        ("species", "true", "counted", "matched", "double counts", "misses", "false positives", "count error %"),
        rows,
        table_id="census-truth",
        caption=f"against the recording's true animals (hvio eval census): position RMSE {rmse}, density-centre offset {off}",
    )


def detection_table(d: DetectionResult) -> Table:
    """Detections per species; with the recording's truth, the animals in view on the same
    keyframes (box count, also per keyframe) and the detector's mAP@0.5 on them."""
    t = d.truth
    header = ("species", "detections", "keyframes with one", "% of keyframes")
    if t is not None:
        header += ("boxes in view (truth)", "mAP@0.5")
    rows = []
    for k, (s, n, f) in enumerate(zip(d.species, d.detections_per_species, d.frames_per_species)):
        row = (s, str(n), str(f), _f(100.0 * f / d.frames_examined if d.frames_examined else float("nan"), 1))
        if t is not None:
            row += (str(t.visible_per_species[k]), _f(t.map50_per_species[k], 3))
        rows.append(row)
    return Table(
        header,
        tuple(rows),
        table_id="detections-table",
        caption=f"detector detections on {d.frames_examined} keyframes, score >= {d.score_threshold:g}",
    )


def section_detections(d: DetectionResult | NotRun) -> Section:
    if isinstance(d, NotRun):
        return Section("detections", "Species detections", (NotRunNote("detector", d.reason),), "not run")
    facts = [
        ("model", f"{d.model} ({d.model_version})"),
        ("frames examined", f"{d.frames_examined} keyframes (left camera), {d.frames_with_detections} with a detection"),
        ("time", f"{_f(d.mean_ms_per_frame, 1)} ms per keyframe (C++ runtime)"),
    ]
    if d.truth is not None:
        facts.append(("truth", f"{d.truth.source}: mAP@0.5 {_f(d.truth.map50, 3)} over all detections (score >= 0.05, COCO practice)"))
    blocks = [
        Table((), tuple(facts)),
        detection_table(d),
        Para(
            "These are detections per keyframe: one animal seen on several keyframes is counted on each. "
            "They are not a census of animals (see Census)." + (f" Per-keyframe counts: {d.csv_file}." if d.csv_file else "")
        ),
    ]
    if d.examples:
        legend = "Red: detections with species and score" + (
            "; green: the boxes of the animals in view, from the recording's truth." if d.truth else "."
        )
        blocks += [
            Para(f"The keyframes with the most detections, spread over the survey. {legend}"),
            Gallery(tuple(e.image for e in d.examples)),
        ]
    else:
        blocks.append(Para("No keyframe had a detection to show."))
    return Section("detections", "Species detections", tuple(blocks))


def _morph_cell(value: float, rel: float | None, unit: str) -> str:
    scale = 1e6 if unit == "cm³" else 100.0
    text = f"{value * scale:.1f} {unit}"
    return text + (f" ({rel * 100:+.0f} %)" if rel is not None else "")


def section_specimens(specimens) -> Section:
    """Each rebuilt animal: held-out PSNR and morphometrics, errors against the simulator's size."""
    title = "Specimens (renders and morphometrics)"
    if isinstance(specimens, NotRun):
        return Section("specimens", title, (NotRunNote("specimen reconstruction", specimens.reason),), "not run")
    units = {"length_m": "cm", "width_m": "cm", "height_m": "cm", "volume_m3": "cm³"}
    rows = []
    for r in specimens.rows:
        m = {k: _morph_cell(v, e, units[k]) for k, v, e in r.morph}
        rows.append(
            (
                str(r.census_id),
                r.species,
                str(r.observations),
                "-" if r.true_id is None else str(r.true_id),
                "-" if r.psnr_db is None else f"{r.psnr_db:.1f}",
                *(m.get(k, "-") for k in units),
                r.note or "-",
            )
        )
    blocks = [
        Para(
            f"The animals the census saw most often, each trained for at most {specimens.train_budget_s:.0f} s "
            "on the simulator's poses and depth, without radiance correction (docs/reconstruction.md). "
            "In brackets: the error against the simulator's true size."
        ),
        Table(
            ("census id", "species", "observations", "true id", "held-out PSNR dB", "length", "width", "height", "volume", "note"),
            tuple(rows),
            table_id="specimens-table",
        ),
    ]
    figs = tuple(r.render for r in specimens.rows if r.render is not None)
    if figs:
        blocks.append(Gallery(figs))
    return Section("specimens", title, tuple(blocks))


def section_files(files: tuple[tuple[str, str], ...]) -> Section:
    return Section("files", "Files", (Table(("file", "what it holds"), files, table_id="files-table"),))


def section_provenance(m: SurveyMeta) -> Section:
    v = m.versions
    ver = ", ".join(f"{k} {v[k]}" for k in sorted(v) if isinstance(v[k], str))
    rows = (
        ("command", m.command),
        ("config", m.config),
        ("run folder", m.run_folder),
        ("created (UTC)", m.created_utc),
        ("versions", ver or "n/a"),
    )
    return Section("provenance", "Provenance", (Table((), rows, table_id="provenance-table"),))


def all_sections(r: SurveyReport) -> list[Section]:
    """The report's sections in reading order."""
    return [
        section_overview(r),
        section_trajectory(r.trajectory),
        section_accuracy(r.accuracy),
        section_health(r.health),
        section_loops(r.loops),
        section_census(r.census),
        section_detections(r.detections),
        section_specimens(r.specimens),
        section_files(r.files),
        section_provenance(r.meta),
    ]
