"""Checkpoint files: plain tensors plus JSON metadata, in one atomically written ``.pt`` file.

A checkpoint is ``torch.save`` of a flat ``dict[str, Tensor]``. Nested state (network and optimiser
state dicts) is flattened: every tensor gets a path-like key, and everything else (the nesting, ints,
floats, RNG states) goes into a JSON document stored as a uint8 tensor under ``"meta.json"``. Loading
uses ``torch.load(weights_only=True)`` only, so opening a run never unpickles code.
"""

from __future__ import annotations

import io
import json
import os
import warnings
from pathlib import Path
from typing import Any

import torch

from kitchen_sim.core.errors import CheckpointError
from kitchen_sim.core.files import write_bytes_atomically

FORMAT = "kitchen_sim.agent.checkpoint"
VERSION = 1
_META_KEY = "meta.json"


def _flatten(value: Any, prefix: str, tensors: dict[str, torch.Tensor]) -> Any:
    """Return a JSON skeleton of ``value`` whose tensors are moved into ``tensors`` under path keys."""
    if isinstance(value, torch.Tensor):
        tensors[prefix] = value.detach().clone()
        return {"tensor": prefix}
    if isinstance(value, dict):
        # Pairs keep non-string keys (optimiser state is keyed by int) through JSON.
        return {"dict": [[k, _flatten(v, f"{prefix}/{k}", tensors)] for k, v in value.items()]}
    if isinstance(value, list | tuple):
        return {"list": [_flatten(v, f"{prefix}/{i}", tensors) for i, v in enumerate(value)]}
    return {"value": value}


def _unflatten(skeleton: Any, tensors: dict[str, torch.Tensor]) -> Any:
    """Rebuild what `_flatten` took apart; a node of another shape raises ValueError, a lost tensor KeyError."""
    if not isinstance(skeleton, dict) or len(skeleton) != 1:
        raise ValueError(f"unexpected node {str(skeleton)[:60]}")
    ((kind, body),) = skeleton.items()
    if kind == "tensor":
        return tensors[body]
    if kind == "dict":
        return {k: _unflatten(v, tensors) for k, v in body}
    if kind == "list":
        return [_unflatten(v, tensors) for v in body]
    if kind == "value":
        return body
    raise ValueError(f"unexpected node kind {kind!r}")


def save_checkpoint(path: str | os.PathLike[str], state: dict[str, Any], meta: dict[str, Any]) -> Path:
    """Write a checkpoint atomically.

    Args:
        path: The ``.pt`` file.
        state: Nested dicts and lists of tensors and JSON scalars (such as ``module.state_dict()``).
        meta: JSON-serialisable metadata; ``kind`` should say what the checkpoint holds.

    Returns:
        The path written.
    """
    tensors: dict[str, torch.Tensor] = {}
    skeleton = _flatten(state, "state", tensors)
    doc = {"format": FORMAT, "version": VERSION, "meta": meta, "state": skeleton}
    tensors[_META_KEY] = torch.frombuffer(bytearray(json.dumps(doc).encode()), dtype=torch.uint8)
    buffer = io.BytesIO()
    torch.save(tensors, buffer)
    return write_bytes_atomically(path, buffer.getvalue())


def load_checkpoint(path: str | os.PathLike[str], *, kind: str | None = None) -> tuple[dict[str, Any], dict[str, Any]]:
    """Read a checkpoint written by `save_checkpoint`.

    Args:
        path: The ``.pt`` file.
        kind: If given, the ``kind`` the metadata must declare.

    Returns:
        ``(state, meta)``.

    Raises:
        CheckpointError: If the file is missing, corrupt, of another format or version, or of another kind.
    """
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"{path}: no such checkpoint")
    try:
        with warnings.catch_warnings():
            # On a plain pickle torch warns at length before it refuses; the error below says it in a line.
            warnings.simplefilter("ignore")
            tensors = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # noqa: BLE001 - torch raises many types for a damaged file
        # torch's own message runs to several sentences of advice about weights_only; the type is enough.
        raise CheckpointError(f"{path}: corrupt checkpoint, not loadable as plain tensors "
                              f"({type(exc).__name__})") from exc
    if not isinstance(tensors, dict) or _META_KEY not in tensors:
        raise CheckpointError(f"{path}: not a kitchen_sim checkpoint (no {_META_KEY})")
    try:
        doc = json.loads(tensors[_META_KEY].numpy().tobytes().decode())
    except (ValueError, TypeError, AttributeError, UnicodeDecodeError) as exc:
        raise CheckpointError(f"{path}: corrupt checkpoint metadata ({exc})") from exc
    except RecursionError:
        raise CheckpointError(f"{path}: corrupt checkpoint metadata (nested too deeply)") from None
    if not isinstance(doc, dict):
        raise CheckpointError(f"{path}: corrupt checkpoint metadata (a {type(doc).__name__}, not a mapping)")
    if doc.get("format") != FORMAT or doc.get("version") != VERSION:
        raise CheckpointError(f"{path}: unsupported checkpoint format {doc.get('format')!r} "
                              f"version {doc.get('version')!r} (expected {FORMAT!r} version {VERSION})")
    meta = doc.get("meta")
    if not isinstance(meta, dict):
        raise CheckpointError(f"{path}: corrupt checkpoint metadata (meta is {meta!r}, not a mapping)")
    if kind is not None and meta.get("kind") != kind:
        raise CheckpointError(f"{path}: holds a {meta.get('kind')!r} checkpoint, expected {kind!r}")
    try:
        state = _unflatten(doc.get("state"), tensors)
    except KeyError as exc:
        raise CheckpointError(f"{path}: corrupt checkpoint, tensor {exc} is missing") from exc
    except (TypeError, ValueError, AttributeError) as exc:
        raise CheckpointError(f"{path}: corrupt checkpoint structure ({type(exc).__name__}: {exc})") from exc
    return state, meta
