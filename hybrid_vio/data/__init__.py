"""The data model: sensor messages, the rig, and sequences that stream them."""

from hybrid_vio.data.encoded import EncodedFrame, EncodedImage
from hybrid_vio.data.messages import ImuSample, Message, MonoFrame, PressureSample, StereoFrame
from hybrid_vio.data.rig import CameraModel, ImuModel, PressureModel, Rig
from hybrid_vio.data.sequence import ReadReport, Sequence

__all__ = [
    "ImuSample",
    "Message",
    "MonoFrame",
    "PressureSample",
    "StereoFrame",
    "CameraModel",
    "ImuModel",
    "PressureModel",
    "Rig",
    "EncodedFrame",
    "EncodedImage",
    "ReadReport",
    "Sequence",
]
