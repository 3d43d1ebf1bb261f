"""The model contract (spec: export/CONTRACT.md), written into ONNX metadata at export and
checked by the C++ runtime at load (runtime_cpp/src/inference/onnx_model.cpp)."""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path

import onnx

from hybrid_vio.errors import ModelError

CONTRACT_KEY = "hvio.contract"
CONTRACT_VERSION = 1


@dataclass(frozen=True)
class TensorSpec:
    name: str
    shape: list[int]  # -1 marks a dynamic dimension
    dtype: str = "float32"


@dataclass(frozen=True)
class ModelContract:
    model_kind: str  # "reliability_net", "detector"
    model_version: str
    inputs: list[TensorSpec]
    outputs: list[TensorSpec]
    class_names: list[str] = field(default_factory=list)
    normalisation: dict | None = None  # {"mean": [...], "std": [...], "scale": ...}
    extra: dict = field(default_factory=dict)  # model-specific facts (feature order, layout)
    contract_version: int = CONTRACT_VERSION

    def to_json(self) -> str:
        d = asdict(self)
        if d["normalisation"] is None:
            del d["normalisation"]
        return json.dumps(d, sort_keys=True)


def attach_contract(onnx_path: str | Path, contract: ModelContract) -> None:
    """Writes the contract into the model's metadata_props (replacing an older one)."""
    model = onnx.load(str(onnx_path))
    kept = [p for p in model.metadata_props if p.key != CONTRACT_KEY]
    del model.metadata_props[:]
    model.metadata_props.extend(kept)
    entry = model.metadata_props.add()
    entry.key = CONTRACT_KEY
    entry.value = contract.to_json()
    onnx.save(model, str(onnx_path))


def read_contract(onnx_path: str | Path) -> dict:
    """Returns the contract as a dict; ModelError naming the file if it is absent or broken."""
    try:
        model = onnx.load(str(onnx_path), load_external_data=False)
    except Exception as exc:  # onnx raises DecodeError, OSError, ...
        raise ModelError(f"{onnx_path}: not a readable ONNX file ({exc})") from None
    for prop in model.metadata_props:
        if prop.key == CONTRACT_KEY:
            try:
                return json.loads(prop.value)
            except json.JSONDecodeError as exc:
                raise ModelError(f"{onnx_path}: metadata '{CONTRACT_KEY}' is not valid JSON ({exc})") from None
    raise ModelError(f"{onnx_path}: metadata key '{CONTRACT_KEY}' is missing (not exported by hvio export?)")
