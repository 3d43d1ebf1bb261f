"""Image-formation models of the water, per colour channel, in linear radiance.

Three models, from the paper's to the simulator's physics:

- ``m7``: ``I = J e^{-b d} + B (1 - e^{-b d})`` (method.md M7) with one radiance J per channel
  (a grey-world scene: the mean albedo times the light is the same at every distance).
- ``seathru``: Sea-thru's split (Akkaynak & Treibitz 2019): backscatter
  ``B (1 - e^{-b_B d})`` with its own coefficient, the direct signal ``J e^{-b_D d}``.
- ``lamps``: M7 plus the vehicle's lamps, rigid with the camera: their light reaches the
  surface over the same distance d as the line of sight, so the lamp-lit radiance adds
  ``L e^{-2 b d} / d^2`` (out and back, inverse square). The lamps' own backscatter is not a
  separate term: it saturates within about a metre and then reads as extra veil, so from
  (pixel, distance) pairs alone it is not separable from B (docs/reconstruction.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

MODELS = ("m7", "seathru", "lamps", "direct")
# parameter names per model, in the fit's vector order
PARAMS = {
    "m7": ("J", "beta_per_m", "B"),
    "seathru": ("J", "beta_D_per_m", "B", "beta_B_per_m"),
    "lamps": ("J", "beta_per_m", "B", "L"),
    "direct": ("J", "beta_per_m"),
}


def predict(model: str, p, d, xp=np):
    """Modelled linear pixel value for distances ``d`` (metres) and parameters ``p`` (PARAMS
    order); ``xp`` = numpy or casadi (the same formula serves the fit and the check)."""
    if model == "m7":
        J, b, B = p[0], p[1], p[2]
        t = xp.exp(-b * d)
        return J * t + B * (1 - t)
    if model == "seathru":
        J, bD, B, bB = p[0], p[1], p[2], p[3]
        return J * xp.exp(-bD * d) + B * (1 - xp.exp(-bB * d))
    if model == "lamps":
        J, b, B, L = p[0], p[1], p[2], p[3]
        t = xp.exp(-b * d)
        return J * t + L * t * t / (d * d) + B * (1 - t)
    if model == "direct":  # Sea-thru's second stage: the signal with the backscatter removed
        return p[0] * xp.exp(-p[1] * d)
    raise ValueError(f"medium model {model!r} is not one of {MODELS}")


@dataclass
class ChannelFit:
    model: str
    params: dict[str, float]
    sigma: dict[str, float]  # 1-sigma from the Gauss-Newton covariance (see fit.py)
    rms: float  # residual RMS, linear units
    n: int

    @property
    def beta_per_m(self) -> float:
        return self.params.get("beta_per_m", self.params.get("beta_D_per_m"))

    @property
    def beta_B_per_m(self) -> float:
        return self.params.get("beta_B_per_m", self.beta_per_m)

    @property
    def B(self) -> float:
        return self.params["B"]


def restore(img_lin: np.ndarray, dist_m: np.ndarray, fits: list[ChannelFit]) -> np.ndarray:
    """M8: true radiance [H, W, C] from linear pixels [H, W, C] and the line-of-sight distance
    [H, W] (NaN = unknown -> NaN out). Sea-thru's split: the backscatter uses beta_B, the
    direct signal beta_D."""
    out = np.full(img_lin.shape, np.nan, dtype=np.float64)
    for c, f in enumerate(fits):
        bB, bD = f.beta_B_per_m, f.beta_per_m
        back = f.B * (1 - np.exp(-bB * dist_m))
        out[..., c] = (img_lin[..., c] - back) * np.exp(bD * dist_m)
    return out
