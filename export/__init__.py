"""torch -> ONNX export with the model contract written into the ONNX metadata."""
