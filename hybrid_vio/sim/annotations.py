"""Per-camera COCO annotations of the animals actually visible in each rendered frame.

Boxes come from the renderer's instance map (occlusion and image borders included), so a box
is what a perfect detector would draw. Each annotation carries ``instance_id`` (the animal's
id in animals.json); categories match the detector's UODD ids (0 sea_cucumber, 1 sea_urchin,
2 scallop) plus 3 starfish.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from hybrid_vio.data.rig import CameraModel
from hybrid_vio.sim.animals import CLASSES, Animal

MIN_AREA_PX = 6


class CocoWriter:
    def __init__(self, cam: CameraModel) -> None:
        self.cam = cam
        self.images: list[dict] = []
        self.annotations: list[dict] = []

    def add_frame(self, t_cam_ns: int, instance: np.ndarray, animals: list[Animal]) -> None:
        image_id = len(self.images)
        self.images.append(
            {
                "id": image_id,
                "file_name": f"{t_cam_ns}.png",
                "width": self.cam.width,
                "height": self.cam.height,
                "timestamp_ns": int(t_cam_ns),
            }
        )
        ids = np.unique(instance)
        for aid in ids[ids >= 0]:
            rows, cols = np.nonzero(instance == aid)
            if len(rows) < MIN_AREA_PX:
                continue
            x0, x1, y0, y1 = int(cols.min()), int(cols.max()) + 1, int(rows.min()), int(rows.max()) + 1
            a = animals[int(aid)]
            self.annotations.append(
                {
                    "id": len(self.annotations),
                    "image_id": image_id,
                    "category_id": a.class_id,
                    "instance_id": int(aid),
                    "bbox": [x0, y0, x1 - x0, y1 - y0],
                    "area": int(len(rows)),
                    "iscrowd": 0,
                }
            )

    def write(self, path: Path) -> None:
        doc = {
            "info": {"description": f"hybrid_vio simulator, {self.cam.name}"},
            "images": self.images,
            "annotations": self.annotations,
            "categories": [{"id": i, "name": c, "supercategory": "animal"} for i, c in enumerate(CLASSES)],
        }
        tmp = Path(f"{path}.tmp")
        tmp.write_text(json.dumps(doc))
        os.replace(tmp, path)
