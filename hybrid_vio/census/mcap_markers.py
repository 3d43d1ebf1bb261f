"""The counted animals in run.mcap: /hvio/animals, a visualization_msgs/MarkerArray (Foxglove's 3D
panel draws each marker as a scene entity): a sphere per animal, sized by its length, coloured by
species, with its id and species as a text marker. Frame "world" (census.json's world_frame)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from hybrid_vio.census.run_files import read_animals_csv

MARKER_ARRAY = "visualization_msgs/msg/MarkerArray"
MARKER = "visualization_msgs/msg/Marker"
COLOURS = {"sea_cucumber": (0.55, 0.35, 0.15), "sea_urchin": (0.1, 0.1, 0.1), "scallop": (1.0, 0.6, 0.1), "starfish": (0.9, 0.2, 0.1)}


def write_animal_markers(w, run_dir: Path, t_ns: int) -> int:
    """Adds /hvio/animals to the open McapWriter ``w`` when the run has animals.csv; returns markers written."""
    path = Path(run_dir) / "animals.csv"
    if not path.is_file():
        return 0
    animals = read_animals_csv(path)
    codec, T = w.codec, w.codec.ts.types
    markers = []
    for i in range(len(animals)):
        r, g, b = COLOURS.get(str(animals.species[i]), (0.5, 0.2, 0.8))
        p = animals.p_w[i]
        size = float(max(animals.length_m[i], 0.03))
        pose = T["geometry_msgs/msg/Pose"](
            position=T["geometry_msgs/msg/Point"](x=float(p[0]), y=float(p[1]), z=float(p[2])),
            orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
        )
        for kind, text, scale in ((2, "", (size, size, 0.5 * size)), (9, f"{i} {animals.species[i]}", (0.0, 0.0, 0.06))):
            markers.append(
                T[MARKER](
                    header=codec.header(t_ns, "world"),
                    ns=f"animals/{'text' if kind == 9 else 'body'}",
                    id=i,
                    type=kind,
                    action=0,
                    pose=pose,
                    scale=T["geometry_msgs/msg/Vector3"](x=scale[0], y=scale[1], z=scale[2]),
                    color=T["std_msgs/msg/ColorRGBA"](r=r, g=g, b=b, a=1.0),
                    lifetime=T["builtin_interfaces/msg/Duration"](sec=0, nanosec=0),
                    frame_locked=False,
                    points=[],
                    colors=[],
                    texture_resource="",
                    texture=T["sensor_msgs/msg/CompressedImage"](header=codec.header(t_ns, "world"), format="", data=np.zeros(0, np.uint8)),
                    uv_coordinates=[],
                    text=text,
                    mesh_resource="",
                    mesh_file=T["visualization_msgs/msg/MeshFile"](filename="", data=np.zeros(0, np.uint8)),
                    mesh_use_embedded_materials=False,
                )
            )
    w.write_raw("/hvio/animals", MARKER_ARRAY, codec.encode(T[MARKER_ARRAY](markers=markers), MARKER_ARRAY), t_ns)
    return len(markers)
