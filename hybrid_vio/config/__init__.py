"""Typed, validated configuration: YAML files in configs/ loaded into frozen dataclasses.

Runtime configs (configs/runtime/*.yaml) are resolved by the C++ loader and seen through
dataclasses generated from its option table (:mod:`hybrid_vio.config.schema`); other configs
(simulator scenes, training) are dataclasses of their own modules, loaded by :func:`from_mapping`.
"""

from hybrid_vio.config.loader import from_mapping, load_config, load_runtime_config, load_yaml

_GENERATED = ("RuntimeConfig", "ImuNoiseConfig", "SmootherConfig", "EstimatorConfig", "InferenceConfig", "FrontendConfig")


def __getattr__(name: str):
    if name in _GENERATED:
        from hybrid_vio.config import schema

        return getattr(schema, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = ["from_mapping", "load_yaml", "load_config", "load_runtime_config", *_GENERATED]
