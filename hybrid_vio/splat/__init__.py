"""3D Gaussian splatting (method.md M9/M10): the C++ CPU rasteriser (hybrid_vio._runtime
splat_render / splat_backward) driven from here, its pure-torch twin (torch_ref) as the
reference, the loss, Adam and densification (train)."""
