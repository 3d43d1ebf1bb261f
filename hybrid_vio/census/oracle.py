"""``hvio run --oracle-boxes``: the census fed with the simulator's true boxes instead of the
detector, so that a census error is the mapping's (back-projection, tracking, merging, M6)."""

from __future__ import annotations

from pathlib import Path

from hybrid_vio.errors import InputError


def oracle_overrides(seq: Path) -> list[str]:
    """The --set overrides that point the census at ``seq``'s cam0 annotations (camera clock + offset)."""
    from hybrid_vio.io.asl import camera_from_sensor_yaml

    coco = seq / "mav0" / "cam0" / "annotations.json"
    if not coco.is_file():
        raise InputError(f"{coco}: --oracle-boxes needs the simulator's annotations (a sequence made by hvio simulate)")
    cam = camera_from_sensor_yaml(seq / "mav0" / "cam0" / "sensor.yaml", "cam0")
    return ["census.enabled=true", f"census.oracle_boxes={coco.resolve()}", f"census.oracle_time_offset_s={cam.time_offset_ns * 1e-9:.9f}"]
