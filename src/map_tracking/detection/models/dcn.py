"""Deformable convolution v2 (DCNv2) without a compiled extension.

``DCN`` has the attributes of the official CenterNet dependency (CharlesShang/DCNv2, pytorch_0.4
branch), so checkpoints load unchanged: ``weight`` [out, in, kh, kw], ``bias`` [out],
``conv_offset_mask`` (a plain Conv2d producing 3*kh*kw channels). Its forward splits the offset conv
output as ``o1, o2, m = chunk(3)``, uses ``offset = cat(o1, o2)`` (channel 2k = dy, 2k+1 = dx of tap k,
taps row-major) and ``mask = sigmoid(m)``; samples outside the image are zero.

Two back ends with the same semantics:
- ``torchvision.ops.deform_conv2d`` (CPU and CUDA) when torchvision is importable;
- ``deform_conv2d_torch``: bilinear sampling with ``grid_sample`` (align_corners=True, zero padding,
  which is exactly DCNv2's / torchvision's interpolation), then one matrix product. Slower and more
  memory hungry, but needs nothing beyond torch.
"""
import math
from typing import Optional, Tuple

import torch
import torch.nn.functional as F
from torch import nn

try:
    from torchvision.ops import deform_conv2d as _tv_deform_conv2d
except ImportError:  # pragma: no cover - depends on the installation
    _tv_deform_conv2d = None

BACKENDS = ('auto', 'torchvision', 'torch')


def _pair(v) -> Tuple[int, int]:
    return (v, v) if isinstance(v, int) else (int(v[0]), int(v[1]))


def torchvision_available() -> bool:
    return _tv_deform_conv2d is not None


def deform_conv2d_torch(x: torch.Tensor, offset: torch.Tensor, weight: torch.Tensor,
                        bias: Optional[torch.Tensor] = None, stride=1, padding=0, dilation=1,
                        mask: Optional[torch.Tensor] = None) -> torch.Tensor:
    """Pure-torch modulated deformable convolution, same signature/semantics as torchvision's.

    x [N, C, H, W]; offset [N, 2*G*kh*kw, Ho, Wo]; mask [N, G*kh*kw, Ho, Wo] or None;
    weight [O, C/groups... ] (groups = 1 only), G offset groups (C divisible by G).
    """
    n, c, h, w = x.shape
    o, c_w, kh, kw = weight.shape
    if c_w != c:
        raise ValueError(f'deform_conv2d_torch supports groups=1 only (weight in-channels {c_w}, input {c})')
    sh, sw = _pair(stride)
    ph, pw = _pair(padding)
    dh, dw = _pair(dilation)
    ho, wo = offset.shape[-2:]
    taps = kh * kw
    groups = offset.shape[1] // (2 * taps)
    if groups < 1 or offset.shape[1] != 2 * groups * taps or c % groups:
        raise ValueError(f'offset has {offset.shape[1]} channels, not a multiple of 2*{taps} dividing C={c}')
    if mask is None:
        mask = x.new_ones((n, groups * taps, ho, wo))
    dtype = x.dtype
    # Base sampling positions of every tap, in input pixels: [taps, Ho, Wo].
    oy = torch.arange(ho, device=x.device, dtype=dtype) * sh - ph
    ox = torch.arange(wo, device=x.device, dtype=dtype) * sw - pw
    ky = (torch.arange(kh, device=x.device, dtype=dtype) * dh).repeat_interleave(kw)
    kx = (torch.arange(kw, device=x.device, dtype=dtype) * dw).repeat(kh)
    base_y = ky.view(taps, 1, 1) + oy.view(1, ho, 1)
    base_x = kx.view(taps, 1, 1) + ox.view(1, 1, wo)
    off = offset.view(n, groups, taps, 2, ho, wo)
    py = base_y + off[:, :, :, 0]                   # [N, G, taps, Ho, Wo]
    px = base_x + off[:, :, :, 1]
    # One zero pixel of padding keeps H, W >= 3 (grid_sample's normalisation needs size > 1) and
    # gives the zero-outside convention; align_corners=True: -1/+1 are the centres of the corner pixels.
    xp = F.pad(x, (1, 1, 1, 1))
    gx = (px + 1.0) * (2.0 / (w + 1)) - 1.0
    gy = (py + 1.0) * (2.0 / (h + 1)) - 1.0
    grid = torch.stack((gx, gy), dim=-1).view(n * groups, taps * ho, wo, 2)
    xg = xp.reshape(n * groups, c // groups, h + 2, w + 2)
    sampled = F.grid_sample(xg, grid, mode='bilinear', padding_mode='zeros', align_corners=True)
    sampled = sampled.view(n, groups, c // groups, taps, ho, wo)
    sampled = sampled * mask.view(n, groups, 1, taps, ho, wo)
    cols = sampled.reshape(n, c * taps, ho * wo)     # index c*taps + k, matching weight.view(O, C*kh*kw)
    out = torch.matmul(weight.reshape(o, c * taps), cols).view(n, o, ho, wo)
    if bias is not None:
        out = out + bias.view(1, o, 1, 1)
    return out


def deform_conv2d(x, offset, weight, bias=None, stride=1, padding=0, dilation=1, mask=None,
                  backend: str = 'auto') -> torch.Tensor:
    """Dispatch to torchvision's op or the pure-torch one.

    ``auto`` takes torchvision's op for CUDA tensors (when importable) and the pure-torch one on
    the CPU, where it measured faster (bench_detector, 2-core Xeon, torch 1.13, input 512: DLA-34
    1.21 s vs 1.79 s per frame, ResNet-18-DCN 273 ms vs 308 ms).
    """
    if backend not in BACKENDS:
        raise ValueError(f'deform_conv2d backend {backend!r}: expected one of {BACKENDS}')
    if backend == 'torch' or (backend == 'auto' and (_tv_deform_conv2d is None or not x.is_cuda)):
        return deform_conv2d_torch(x, offset, weight, bias, stride, padding, dilation, mask)
    if _tv_deform_conv2d is None:
        raise RuntimeError('deform_conv2d backend "torchvision" requested but torchvision.ops is not importable')
    return _tv_deform_conv2d(x, offset, weight, bias, stride=_pair(stride), padding=_pair(padding),
                             dilation=_pair(dilation), mask=mask)


class DCN(nn.Module):
    """Modulated deformable conv with DCNv2's parameter layout (weight, bias, conv_offset_mask)."""

    def __init__(self, in_channels: int, out_channels: int, kernel_size=3, stride=1, padding=1,
                 dilation=1, deformable_groups: int = 1, backend: str = 'auto'):
        super().__init__()
        if backend not in BACKENDS:
            raise ValueError(f'DCN backend {backend!r}: expected one of {BACKENDS}')
        self.in_channels = in_channels
        self.out_channels = out_channels
        self.kernel_size = _pair(kernel_size)
        self.stride = _pair(stride)
        self.padding = _pair(padding)
        self.dilation = _pair(dilation)
        self.deformable_groups = deformable_groups
        self.backend = backend
        kh, kw = self.kernel_size
        self.weight = nn.Parameter(torch.empty(out_channels, in_channels, kh, kw))
        self.bias = nn.Parameter(torch.empty(out_channels))
        self.conv_offset_mask = nn.Conv2d(in_channels, deformable_groups * 3 * kh * kw, self.kernel_size,
                                          stride=self.stride, padding=self.padding, bias=True)
        self.reset_parameters()

    def reset_parameters(self):
        # DCNv2's init: uniform(-1/sqrt(n), 1/sqrt(n)) weight, zero bias, zero offsets/mask logits.
        n = self.in_channels * self.kernel_size[0] * self.kernel_size[1]
        stdv = 1.0 / math.sqrt(n)
        nn.init.uniform_(self.weight, -stdv, stdv)
        nn.init.zeros_(self.bias)
        nn.init.zeros_(self.conv_offset_mask.weight)
        nn.init.zeros_(self.conv_offset_mask.bias)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        out = self.conv_offset_mask(x)
        o1, o2, m = torch.chunk(out, 3, dim=1)
        offset = torch.cat((o1, o2), dim=1)
        mask = torch.sigmoid(m)
        return deform_conv2d(x, offset, self.weight, self.bias, self.stride, self.padding, self.dilation,
                             mask, backend=self.backend)

    def extra_repr(self) -> str:
        return (f'{self.in_channels}, {self.out_channels}, kernel_size={self.kernel_size}, '
                f'stride={self.stride}, padding={self.padding}, backend={self.backend}')
