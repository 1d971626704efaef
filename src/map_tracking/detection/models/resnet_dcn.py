"""ResNet with deformable-conv up-sampling (official ``resdcn_<layers>``, e.g. BBox-ResNet-18).

Layer names follow xingyizhou/CenterNet ``src/lib/models/networks/resnet_dcn.py``: torchvision-style
ResNet (conv1, bn1, layer1..4) then ``deconv_layers`` = 3 x [DCN 3x3, BN, ReLU, ConvTranspose 4x4 s2,
BN, ReLU] (indices 0,1,3,4 / 6,7,9,10 / 12,13,15,16), then the heads. Output stride 4.
"""
from typing import Dict, List

import torch
from torch import nn

from .common import BN_MOMENTUM, HeadsMixin, fill_up_weights
from .dcn import DCN


class BasicBlock(nn.Module):
    expansion = 1

    def __init__(self, inplanes: int, planes: int, stride: int = 1, downsample=None):
        super().__init__()
        self.conv1 = nn.Conv2d(inplanes, planes, 3, stride=stride, padding=1, bias=False)
        self.bn1 = nn.BatchNorm2d(planes, momentum=BN_MOMENTUM)
        self.relu = nn.ReLU(inplace=True)
        self.conv2 = nn.Conv2d(planes, planes, 3, stride=1, padding=1, bias=False)
        self.bn2 = nn.BatchNorm2d(planes, momentum=BN_MOMENTUM)
        self.downsample = downsample

    def forward(self, x):
        residual = x if self.downsample is None else self.downsample(x)
        out = self.relu(self.bn1(self.conv1(x)))
        out = self.bn2(self.conv2(out))
        return self.relu(out + residual)


RESNET_LAYERS = {18: [2, 2, 2, 2], 34: [3, 4, 6, 3]}


class PoseResNetDCN(HeadsMixin, nn.Module):
    def __init__(self, num_layers: int, heads: Dict[str, int], head_conv: int = 64,
                 dcn_backend: str = 'auto'):
        super().__init__()
        if num_layers not in RESNET_LAYERS:
            raise ValueError(f'resdcn: {num_layers} layers not supported (expected one of {sorted(RESNET_LAYERS)})')
        layers = RESNET_LAYERS[num_layers]
        self.inplanes = 64
        self.conv1 = nn.Conv2d(3, 64, kernel_size=7, stride=2, padding=3, bias=False)
        self.bn1 = nn.BatchNorm2d(64, momentum=BN_MOMENTUM)
        self.relu = nn.ReLU(inplace=True)
        self.maxpool = nn.MaxPool2d(kernel_size=3, stride=2, padding=1)
        self.layer1 = self._make_layer(64, layers[0])
        self.layer2 = self._make_layer(128, layers[1], stride=2)
        self.layer3 = self._make_layer(256, layers[2], stride=2)
        self.layer4 = self._make_layer(512, layers[3], stride=2)
        self.deconv_layers = self._make_deconv_layers([256, 128, 64], dcn_backend)
        self._add_heads(heads, 64, head_conv)

    def _make_layer(self, planes: int, blocks: int, stride: int = 1) -> nn.Sequential:
        downsample = None
        if stride != 1 or self.inplanes != planes:
            downsample = nn.Sequential(
                nn.Conv2d(self.inplanes, planes, kernel_size=1, stride=stride, bias=False),
                nn.BatchNorm2d(planes, momentum=BN_MOMENTUM))
        mods: List[nn.Module] = [BasicBlock(self.inplanes, planes, stride, downsample)]
        self.inplanes = planes
        mods += [BasicBlock(planes, planes) for _ in range(1, blocks)]
        return nn.Sequential(*mods)

    def _make_deconv_layers(self, filters: List[int], dcn_backend: str) -> nn.Sequential:
        mods: List[nn.Module] = []
        for planes in filters:
            up = nn.ConvTranspose2d(planes, planes, kernel_size=4, stride=2, padding=1, output_padding=0,
                                    bias=False)
            fill_up_weights(up)
            mods += [DCN(self.inplanes, planes, 3, stride=1, padding=1, dilation=1, backend=dcn_backend),
                     nn.BatchNorm2d(planes, momentum=BN_MOMENTUM), nn.ReLU(inplace=True),
                     up, nn.BatchNorm2d(planes, momentum=BN_MOMENTUM), nn.ReLU(inplace=True)]
            self.inplanes = planes
        return nn.Sequential(*mods)

    def forward(self, x: torch.Tensor) -> Dict[str, torch.Tensor]:
        x = self.maxpool(self.relu(self.bn1(self.conv1(x))))
        x = self.layer4(self.layer3(self.layer2(self.layer1(x))))
        return self._run_heads(self.deconv_layers(x))
