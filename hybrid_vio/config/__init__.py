"""Typed, validated configuration: YAML files in configs/ loaded into frozen dataclasses."""

from hybrid_vio.config.loader import from_mapping, load_yaml, load_config
from hybrid_vio.config.schema import EstimatorConfig, ImuNoiseConfig, InferenceConfig, RuntimeConfig, SmootherConfig

__all__ = [
    "from_mapping",
    "load_yaml",
    "load_config",
    "EstimatorConfig",
    "ImuNoiseConfig",
    "InferenceConfig",
    "RuntimeConfig",
    "SmootherConfig",
]
