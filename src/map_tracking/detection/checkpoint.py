"""Checkpoint files in the official CenterNet layout.

Official format (``save_model`` in models/model.py): ``{'epoch': int, 'state_dict': sd}``, optionally
with ``'optimizer'``; keys may carry a DataParallel ``module.`` prefix. Unlike the official
``load_model`` (which skips, drops or keeps init values for anything that does not match), loading
here is strict: a missing key, an unexpected key or a shape mismatch raises ``CheckpointMismatchError``
naming them. The one explicit exception is a model's ``unused_keys`` (DLA's ImageNet ``base.fc``,
never used by forward): a file without them still loads, and the report says so.
"""
import os
import pickle
from dataclasses import dataclass, field
from typing import Dict, List, Mapping, Optional, Tuple, Union

import torch
from torch import nn

PREFIX = 'module.'
_MAX_LISTED = 12


class CheckpointMismatchError(RuntimeError):
    """The checkpoint's keys or shapes do not fit the model (a wrong architecture, task or class count)."""

    def __init__(self, message: str, missing: List[str], unexpected: List[str],
                 mismatched: List[Tuple[str, tuple, tuple]]):
        super().__init__(message)
        self.missing = missing
        self.unexpected = unexpected
        self.mismatched = mismatched


@dataclass
class LoadReport:
    source: str
    epoch: Optional[int]
    num_tensors: int
    filled_unused: List[str] = field(default_factory=list)   # unused keys absent from the file (kept at init)
    stripped_prefix: bool = False


def read_checkpoint(path: str, allow_pickle: bool = False) -> Tuple[Dict[str, torch.Tensor], Optional[int], bool]:
    """Read a file -> (state_dict without 'module.' prefixes, epoch or None, whether a prefix was stripped).

    Accepts ``{'state_dict': ..., 'epoch': ...}`` (official; extra entries such as 'optimizer' are
    ignored) or a bare state_dict. Uses ``torch.load(weights_only=True)``: tensors and plain
    containers only, no arbitrary pickled code. torch 1.13's safe unpickler rejects floats, so a file
    with an optimizer state (official model_last.pth) needs ``allow_pickle=True`` (trusted files only).
    """
    if not os.path.isfile(path):
        raise FileNotFoundError(f'checkpoint file {path!r} does not exist')
    try:
        obj = torch.load(path, map_location='cpu', weights_only=not allow_pickle)
    except pickle.UnpicklingError as e:
        raise ValueError(f'checkpoint {path!r} holds more than tensors and plain containers (e.g. an optimizer '
                         f'state) and was not unpickled: keep only {{"epoch", "state_dict"}}, or load it with '
                         f'allow_pickle=True if you trust the file ({str(e).splitlines()[0][:200]})') from None
    epoch = None
    if isinstance(obj, Mapping) and 'state_dict' in obj:
        epoch = obj.get('epoch')
        sd = obj['state_dict']
    else:
        sd = obj
    if not isinstance(sd, Mapping) or not all(isinstance(v, torch.Tensor) for v in sd.values()):
        raise ValueError(f'checkpoint {path!r}: expected {{"epoch", "state_dict"}} or a state_dict of tensors, '
                         f'got {type(obj).__name__} with keys {list(obj)[:5] if isinstance(obj, Mapping) else "-"}')
    sd, stripped = strip_prefix(sd)
    return sd, (int(epoch) if epoch is not None else None), stripped


def checkpoint_classes(path: str, task: str) -> Tuple[Optional[int], Optional[List[str]]]:
    """(number of classes of the file's heatmap head, the class names the file stores) -- None where unknown.

    The number comes from the last heatmap convolution (``hm.<last>.weight``, official layout); our own
    training stores ``'classes'`` (e.g. ['person']) next to the state_dict. For multi_pose the heatmap head
    is the person centre (1 class) and ``hm_hp`` the keypoints, so the names default to ('person',).
    """
    try:
        obj = torch.load(path, map_location='cpu', weights_only=True)
    except (pickle.UnpicklingError, RuntimeError, OSError, EOFError):
        return None, None
    names = obj.get('classes') if isinstance(obj, Mapping) else None
    if not (isinstance(names, (list, tuple)) and names and all(isinstance(n, str) and n for n in names)):
        names = None
    sd = obj.get('state_dict', obj) if isinstance(obj, Mapping) else {}
    sd, _ = strip_prefix(sd) if isinstance(sd, Mapping) else ({}, False)
    convs = sorted((int(k.split('.')[1]), v) for k, v in sd.items()
                   if isinstance(v, torch.Tensor) and k.startswith('hm.') and k.endswith('.weight') and v.dim() == 4
                   and k.split('.')[1].isdigit())
    n = int(convs[-1][1].shape[0]) if convs else None
    if names is not None and n is not None and len(names) != n:
        names = None
    return n, (list(names) if names is not None else None)


def strip_prefix(sd: Mapping[str, torch.Tensor], prefix: str = PREFIX) -> Tuple[Dict[str, torch.Tensor], bool]:
    out, stripped = {}, False
    for k, v in sd.items():
        if k.startswith(prefix):
            k, stripped = k[len(prefix):], True
        out[k] = v
    return out, stripped


def _listing(keys) -> str:
    keys = list(keys)
    shown = ', '.join(keys[:_MAX_LISTED])
    return shown + (f', ... ({len(keys) - _MAX_LISTED} more)' if len(keys) > _MAX_LISTED else '')


def load_state_dict_strict(model: nn.Module, sd: Mapping[str, torch.Tensor], source: str = '<state_dict>',
                           unused_keys: Optional[Tuple[str, ...]] = None) -> List[str]:
    """Load strictly; returns the unused keys that were absent and kept at init. Raises CheckpointMismatchError."""
    if unused_keys is None:
        unused_keys = tuple(getattr(model, 'unused_keys', ()))
    own = model.state_dict()
    missing = [k for k in own if k not in sd]
    filled = [k for k in missing if k in unused_keys]
    missing = [k for k in missing if k not in unused_keys]
    unexpected = [k for k in sd if k not in own]
    mismatched = [(k, tuple(sd[k].shape), tuple(own[k].shape)) for k in own
                  if k in sd and tuple(sd[k].shape) != tuple(own[k].shape)]
    if missing or unexpected or mismatched:
        arch = f"{getattr(model, 'arch_name', type(model).__name__)}/{getattr(model, 'task', '?')}"
        parts = [f'checkpoint {source} does not fit model {arch} (wrong architecture, task or class count?)']
        if missing:
            parts.append(f'{len(missing)} missing keys: {_listing(missing)}')
        if unexpected:
            parts.append(f'{len(unexpected)} unexpected keys: {_listing(unexpected)}')
        if mismatched:
            parts.append(f'{len(mismatched)} shape mismatches (file vs model): '
                         + _listing(f'{k} {list(a)} vs {list(b)}' for k, a, b in mismatched))
        raise CheckpointMismatchError('; '.join(parts), missing, unexpected, mismatched)
    full = dict(sd)
    for k in filled:
        full[k] = own[k]
    model.load_state_dict(full, strict=True)
    return filled


def load_checkpoint(model: nn.Module, source: Union[str, Mapping[str, torch.Tensor]],
                    allow_pickle: bool = False) -> LoadReport:
    """Load a checkpoint file (or an in-memory state_dict) into model, strictly (see module doc)."""
    if isinstance(source, str):
        sd, epoch, stripped = read_checkpoint(source, allow_pickle)
        name = repr(source)
    else:
        sd, stripped = strip_prefix(source)
        epoch, name = None, '<state_dict>'
    filled = load_state_dict_strict(model, sd, name)
    return LoadReport(source=name, epoch=epoch, num_tensors=len(sd), filled_unused=filled,
                      stripped_prefix=stripped)


def save_checkpoint(model: nn.Module, path: str, epoch: int = 0, legacy_format: bool = False,
                    include_unused: bool = True) -> None:
    """Save ``{'epoch', 'state_dict'}`` as the official save_model does (no 'module.' prefix).

    legacy_format=True writes torch's pre-1.6 (non-zip) serialisation, as the released files use.
    """
    if isinstance(model, nn.DataParallel):
        model = model.module
    sd = model.state_dict()
    if not include_unused:
        for k in getattr(model, 'unused_keys', ()):
            sd.pop(k, None)
    torch.save({'epoch': int(epoch), 'state_dict': sd}, path,
               _use_new_zipfile_serialization=not legacy_format)
