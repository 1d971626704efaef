"""DLA-34 with deformable-conv IDA up-sampling (official ``dla_34``, BBox-/Pose-DLA-34).

Layer names follow xingyizhou/CenterNet ``src/lib/models/networks/pose_dla_dcn.py``: ``base`` (the DLA
backbone: base_layer, level0..5 and the unused ImageNet classifier ``base.fc``), ``dla_up`` (ida_0..2),
``ida_up``, then the heads. ``DeformConv`` registers ``actf`` (BN+ReLU) before ``conv`` (DCN), as
the official file does, so state_dict order matches too. Output stride 4.

``base.fc`` (Conv2d 512->1000, 1x1) is never used by forward(); the official ``get_pose_net`` always
builds it (``pretrained=True`` adds it) and the released checkpoints contain it, so it is kept here
for strict loading and listed in ``UNUSED_KEYS`` for checkpoints saved without it.
"""
from typing import Dict, List, Sequence

import numpy as np
import torch
from torch import nn

from .common import BN_MOMENTUM, HeadsMixin, fill_up_weights
from .dcn import DCN


class BasicBlock(nn.Module):
    def __init__(self, inplanes: int, planes: int, stride: int = 1, dilation: int = 1):
        super().__init__()
        self.conv1 = nn.Conv2d(inplanes, planes, 3, stride=stride, padding=dilation, bias=False, dilation=dilation)
        self.bn1 = nn.BatchNorm2d(planes, momentum=BN_MOMENTUM)
        self.relu = nn.ReLU(inplace=True)
        self.conv2 = nn.Conv2d(planes, planes, 3, stride=1, padding=dilation, bias=False, dilation=dilation)
        self.bn2 = nn.BatchNorm2d(planes, momentum=BN_MOMENTUM)

    def forward(self, x, residual=None):
        if residual is None:
            residual = x
        out = self.relu(self.bn1(self.conv1(x)))
        out = self.bn2(self.conv2(out))
        return self.relu(out + residual)


class Root(nn.Module):
    def __init__(self, in_channels: int, out_channels: int, kernel_size: int, residual: bool):
        super().__init__()
        self.conv = nn.Conv2d(in_channels, out_channels, 1, stride=1, bias=False, padding=(kernel_size - 1) // 2)
        self.bn = nn.BatchNorm2d(out_channels, momentum=BN_MOMENTUM)
        self.relu = nn.ReLU(inplace=True)
        self.residual = residual

    def forward(self, *children):
        x = self.bn(self.conv(torch.cat(children, 1)))
        if self.residual:
            x = x + children[0]
        return self.relu(x)


class Tree(nn.Module):
    def __init__(self, levels: int, in_channels: int, out_channels: int, stride: int = 1,
                 level_root: bool = False, root_dim: int = 0, root_kernel_size: int = 1,
                 dilation: int = 1, root_residual: bool = False):
        super().__init__()
        if root_dim == 0:
            root_dim = 2 * out_channels
        if level_root:
            root_dim += in_channels
        if levels == 1:
            self.tree1 = BasicBlock(in_channels, out_channels, stride, dilation=dilation)
            self.tree2 = BasicBlock(out_channels, out_channels, 1, dilation=dilation)
            self.root = Root(root_dim, out_channels, root_kernel_size, root_residual)
        else:
            self.tree1 = Tree(levels - 1, in_channels, out_channels, stride, root_dim=0,
                              root_kernel_size=root_kernel_size, dilation=dilation, root_residual=root_residual)
            self.tree2 = Tree(levels - 1, out_channels, out_channels, root_dim=root_dim + out_channels,
                              root_kernel_size=root_kernel_size, dilation=dilation, root_residual=root_residual)
        self.level_root = level_root
        self.levels = levels
        self.downsample = nn.MaxPool2d(stride, stride=stride) if stride > 1 else None
        self.project = None
        if in_channels != out_channels:
            self.project = nn.Sequential(
                nn.Conv2d(in_channels, out_channels, kernel_size=1, stride=1, bias=False),
                nn.BatchNorm2d(out_channels, momentum=BN_MOMENTUM))

    def forward(self, x, residual=None, children=None):
        children = [] if children is None else children
        bottom = self.downsample(x) if self.downsample is not None else x
        if self.level_root:
            children.append(bottom)
        if self.levels == 1:
            residual = self.project(bottom) if self.project is not None else bottom
            x1 = self.tree1(x, residual)
            x2 = self.tree2(x1)
            return self.root(x2, x1, *children)
        # levels > 1: the official code also computes project(bottom) here and passes it to tree1,
        # which ignores it (a Tree computes its own residual); skipping it gives identical outputs.
        x1 = self.tree1(x)
        children.append(x1)
        return self.tree2(x1, children=children)


class DLA(nn.Module):
    def __init__(self, levels: Sequence[int], channels: Sequence[int], num_classes: int = 1000):
        super().__init__()
        self.channels = list(channels)
        self.base_layer = nn.Sequential(
            nn.Conv2d(3, channels[0], kernel_size=7, stride=1, padding=3, bias=False),
            nn.BatchNorm2d(channels[0], momentum=BN_MOMENTUM), nn.ReLU(inplace=True))
        self.level0 = self._make_conv_level(channels[0], channels[0], levels[0])
        self.level1 = self._make_conv_level(channels[0], channels[1], levels[1], stride=2)
        self.level2 = Tree(levels[2], channels[1], channels[2], 2, level_root=False)
        self.level3 = Tree(levels[3], channels[2], channels[3], 2, level_root=True)
        self.level4 = Tree(levels[4], channels[3], channels[4], 2, level_root=True)
        self.level5 = Tree(levels[5], channels[4], channels[5], 2, level_root=True)
        # Unused ImageNet classifier, present in the official model and released files (see module doc).
        self.fc = nn.Conv2d(channels[-1], num_classes, kernel_size=1, stride=1, padding=0, bias=True)

    @staticmethod
    def _make_conv_level(inplanes: int, planes: int, convs: int, stride: int = 1, dilation: int = 1):
        mods: List[nn.Module] = []
        for i in range(convs):
            mods += [nn.Conv2d(inplanes, planes, 3, stride=stride if i == 0 else 1, padding=dilation,
                               bias=False, dilation=dilation),
                     nn.BatchNorm2d(planes, momentum=BN_MOMENTUM), nn.ReLU(inplace=True)]
            inplanes = planes
        return nn.Sequential(*mods)

    def forward(self, x) -> List[torch.Tensor]:
        y = []
        x = self.base_layer(x)
        for i in range(6):
            x = getattr(self, f'level{i}')(x)
            y.append(x)
        return y


def dla34() -> DLA:
    return DLA([1, 1, 1, 2, 2, 1], [16, 32, 64, 128, 256, 512])


class DeformConv(nn.Module):
    def __init__(self, chi: int, cho: int, dcn_backend: str = 'auto'):
        super().__init__()
        self.actf = nn.Sequential(nn.BatchNorm2d(cho, momentum=BN_MOMENTUM), nn.ReLU(inplace=True))
        self.conv = DCN(chi, cho, kernel_size=3, stride=1, padding=1, dilation=1, deformable_groups=1,
                        backend=dcn_backend)

    def forward(self, x):
        return self.actf(self.conv(x))


class IDAUp(nn.Module):
    def __init__(self, o: int, channels: Sequence[int], up_f: Sequence[int], dcn_backend: str = 'auto'):
        super().__init__()
        for i in range(1, len(channels)):
            c, f = int(channels[i]), int(up_f[i])
            proj = DeformConv(c, o, dcn_backend)
            node = DeformConv(o, o, dcn_backend)
            up = nn.ConvTranspose2d(o, o, f * 2, stride=f, padding=f // 2, output_padding=0, groups=o, bias=False)
            fill_up_weights(up)
            setattr(self, f'proj_{i}', proj)
            setattr(self, f'up_{i}', up)
            setattr(self, f'node_{i}', node)

    def forward(self, layers: List[torch.Tensor], startp: int, endp: int) -> None:
        for i in range(startp + 1, endp):
            j = i - startp
            layers[i] = getattr(self, f'up_{j}')(getattr(self, f'proj_{j}')(layers[i]))
            layers[i] = getattr(self, f'node_{j}')(layers[i] + layers[i - 1])


class DLAUp(nn.Module):
    def __init__(self, startp: int, channels: Sequence[int], scales: Sequence[int], dcn_backend: str = 'auto'):
        super().__init__()
        self.startp = startp
        channels = list(channels)
        in_channels = list(channels)
        scales = np.array(scales, dtype=int)
        for i in range(len(channels) - 1):
            j = -i - 2
            setattr(self, f'ida_{i}', IDAUp(channels[j], in_channels[j:], scales[j:] // scales[j], dcn_backend))
            scales[j + 1:] = scales[j]
            in_channels[j + 1:] = [channels[j] for _ in channels[j + 1:]]

    def forward(self, layers: List[torch.Tensor]) -> List[torch.Tensor]:
        layers = list(layers)
        out = [layers[-1]]
        for i in range(len(layers) - self.startp - 1):
            getattr(self, f'ida_{i}')(layers, len(layers) - i - 2, len(layers))
            out.insert(0, layers[-1])
        return out


class DLASeg(HeadsMixin, nn.Module):
    UNUSED_KEYS = ('base.fc.weight', 'base.fc.bias')

    def __init__(self, heads: Dict[str, int], head_conv: int = 256, down_ratio: int = 4,
                 last_level: int = 5, dcn_backend: str = 'auto'):
        super().__init__()
        if down_ratio != 4:
            raise ValueError(f'DLASeg: down_ratio {down_ratio} not supported (the official models use 4)')
        self.first_level = int(np.log2(down_ratio))
        self.last_level = last_level
        self.base = dla34()
        channels = self.base.channels
        scales = [2 ** i for i in range(len(channels[self.first_level:]))]
        self.dla_up = DLAUp(self.first_level, channels[self.first_level:], scales, dcn_backend)
        out_channel = channels[self.first_level]
        self.ida_up = IDAUp(out_channel, channels[self.first_level:self.last_level],
                            [2 ** i for i in range(self.last_level - self.first_level)], dcn_backend)
        self._add_heads(heads, channels[self.first_level], head_conv)

    def forward(self, x: torch.Tensor) -> Dict[str, torch.Tensor]:
        x = self.dla_up(self.base(x))
        y = [x[i].clone() for i in range(self.last_level - self.first_level)]
        self.ida_up(y, 0, len(y))
        return self._run_heads(y[-1])
