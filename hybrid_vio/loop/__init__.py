"""Loop closure's Python side: the place-recognition vocabulary (training, provenance)."""
