"""Checkpoints: ``torch.save`` of plain data only, loaded with ``weights_only=True``.

A checkpoint is a dict::

    format_version  int, FORMAT_VERSION when written
    kind            "stage1" (encoder + heads) | "diffusion" (encoder + EMA denoiser) | "actor" (encoder + actor-critic)
    signature       sha256 of the kind and every state-dict entry's name and shape (the architecture)
    configs         {module name: its config dataclass as a dict}  (rebuilds the modules)
    state           {module name: state_dict}  (the input normaliser lives in the encoder's buffers)
    meta            plain data: stage, preset, seed, ablation, budgets, torch version, ...

Loading rebuilds every module from ``configs``, checks the rebuilt architecture against ``signature``
and raises :class:`~grasptune_sdk.errors.CheckpointError` for another format version, another kind or
another architecture, never a raw unpickling or size-mismatch traceback.
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import asdict, dataclass, fields, is_dataclass
from pathlib import Path

import torch
from torch import nn

from ..errors import CheckpointError
from ..observation import LEGACY_STATE_DIM
from .actor import ActorConfig, ActorCritic
from .diffusion import DiffusionConfig, DiffusionPolicy
from .encoder import ContactSemanticEncoder, EncoderConfig
from .heads import HeadConfig, StageIHeads
from .unet import UNetConfig

FORMAT_VERSION = 1
KINDS = {
    "stage1": {"encoder": (ContactSemanticEncoder, EncoderConfig), "heads": (StageIHeads, HeadConfig)},
    "diffusion": {"encoder": (ContactSemanticEncoder, EncoderConfig), "diffusion": (DiffusionPolicy, DiffusionConfig)},
    "actor": {"encoder": (ContactSemanticEncoder, EncoderConfig), "actor": (ActorCritic, ActorConfig)},
}


@dataclass
class LoadedCheckpoint:
    kind: str
    modules: dict[str, nn.Module]  # in eval mode
    meta: dict
    path: Path


def config_to_dict(cfg) -> dict:
    return asdict(cfg)


# config fields added after checkpoints were first written, with the value every older checkpoint has
# (its config dict lacks the field); a field missing from this table takes the dataclass default
_ADDED_FIELDS = {EncoderConfig: {"state_dim": LEGACY_STATE_DIM}}


def config_from_dict(cls, data: dict):
    """Inverse of :func:`config_to_dict` for the config dataclasses here (nested UNetConfig, tuples)."""
    kwargs = {}
    for f in fields(cls):
        if f.name not in data:
            if f.name in _ADDED_FIELDS.get(cls, {}):
                kwargs[f.name] = _ADDED_FIELDS[cls][f.name]
            continue
        v = data[f.name]
        if cls is DiffusionConfig and f.name == "unet":
            v = config_from_dict(UNetConfig, v)
        elif isinstance(v, list):
            v = tuple(v)
        kwargs[f.name] = v
    return cls(**kwargs)


def signature(kind: str, modules: dict[str, nn.Module]) -> str:
    h = hashlib.sha256(kind.encode())
    for name in sorted(modules):
        for key, t in modules[name].state_dict().items():
            h.update(f"{name}.{key}:{tuple(t.shape)};".encode())
    return h.hexdigest()[:16]


def save_checkpoint(path: str | os.PathLike[str], kind: str, modules: dict[str, nn.Module], meta: dict) -> Path:
    """Write ``modules`` (each with a dataclass ``config`` attribute) as a ``kind`` checkpoint; atomic."""
    if kind not in KINDS or set(modules) != set(KINDS[kind]):
        raise CheckpointError(f"a {kind!r} checkpoint holds modules {sorted(KINDS.get(kind, {}))}, "
                              f"got {sorted(modules)}")
    for name, m in modules.items():
        if not is_dataclass(getattr(m, "config", None)):
            raise CheckpointError(f"module {name!r} has no dataclass config to rebuild it from")
    blob = {
        "format_version": FORMAT_VERSION, "kind": kind, "signature": signature(kind, modules),
        "configs": {n: config_to_dict(m.config) for n, m in modules.items()},
        "state": {n: {k: v.detach().cpu() for k, v in m.state_dict().items()} for n, m in modules.items()},
        # a JSON round trip keeps meta to the plain types weights_only loading accepts
        "meta": json.loads(json.dumps(dict(meta, torch_version=str(torch.__version__)), default=str)),
    }
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    torch.save(blob, tmp)
    os.replace(tmp, path)
    return path


def load_checkpoint(path: str | os.PathLike[str], kinds: tuple[str, ...] | None = None) -> LoadedCheckpoint:
    """Load and verify a checkpoint; ``kinds`` restricts which kinds are accepted."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"{path}: no such checkpoint file")
    try:
        blob = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # unpickling errors come in many types; all mean "not our checkpoint"
        raise CheckpointError(f"{path}: not a readable GraspTune checkpoint ({type(exc).__name__}: {exc})") from exc
    if not isinstance(blob, dict) or "format_version" not in blob:
        raise CheckpointError(f"{path}: not a GraspTune checkpoint (no format_version)")
    if blob["format_version"] != FORMAT_VERSION:
        raise CheckpointError(f"{path}: checkpoint format version {blob['format_version']}, this GraspTune reads "
                              f"version {FORMAT_VERSION}; retrain with grasptune_sdk.learn.train")
    kind = blob.get("kind")
    if kind not in KINDS or (kinds is not None and kind not in kinds):
        raise CheckpointError(f"{path}: checkpoint kind {kind!r}, accepted {list(kinds or KINDS)}")
    try:
        modules = {n: cls(config_from_dict(cfg_cls, blob["configs"][n])) for n, (cls, cfg_cls) in KINDS[kind].items()}
    except Exception as exc:
        raise CheckpointError(f"{path}: cannot rebuild the architecture from its config ({exc})") from exc
    if signature(kind, modules) != blob.get("signature"):
        raise CheckpointError(f"{path}: architecture signature {blob.get('signature')} does not match this "
                              f"GraspTune's {signature(kind, modules)} for the same config; retrain")
    for n, m in modules.items():
        m.load_state_dict(blob["state"][n], strict=True)
        m.eval()
    return LoadedCheckpoint(kind, modules, dict(blob.get("meta", {})), path)
