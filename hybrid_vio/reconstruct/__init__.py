"""Per-specimen reconstruction (method.md section 3): keyframes of one animal, cropped and
radiance-corrected with the fitted medium, trained as 3D Gaussians, measured."""
