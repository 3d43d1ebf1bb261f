"""The water's image formation (method.md M7/M8): fitted from pixels of known distance and
inverted to the true radiance. See docs/reconstruction.md."""
