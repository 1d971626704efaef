"""MobileNetV2 light backbone with CenterNet up-sampling and heads (for our own trained weights).

``base`` is torchvision's ``mobilenet_v2().features`` wrapped so that ``base.state_dict()`` has exactly
torchvision's ``features.*`` keys: ImageNet weights in torchvision layout load with
``load_torchvision_backbone`` (which drops ``classifier.*``). The neck is plain-conv (no DCN, cheap on
CPU): 1x1 lateral projections of the stride-4/8/16/32 features to 64 channels, top-down through
depthwise bilinear-initialised ConvTranspose2d (as in the official IDA ``up_*``), each merge followed
by a depthwise-separable 3x3 conv. Heads as in the official models (head_conv 64), output stride 4.
"""
from typing import Dict, Mapping

import torch
from torch import nn
from torchvision.models import mobilenet_v2

from .common import BN_MOMENTUM, HeadsMixin, fill_up_weights

# Indices into torchvision's mobilenet_v2().features after which the stride-4/8/16/32 maps are taken,
# and their channel counts.
TAPS = (3, 6, 13, 18)
TAP_CHANNELS = (24, 32, 96, 1280)


class MobileNetV2Base(nn.Module):
    def __init__(self):
        super().__init__()
        self.features = mobilenet_v2(weights=None).features

    def forward(self, x):
        outs = []
        for i, layer in enumerate(self.features):
            x = layer(x)
            if i in TAPS:
                outs.append(x)
        return outs


def _conv_bn_relu(cin: int, cout: int, k: int = 1, groups: int = 1) -> nn.Sequential:
    return nn.Sequential(nn.Conv2d(cin, cout, k, padding=k // 2, groups=groups, bias=False),
                         nn.BatchNorm2d(cout, momentum=BN_MOMENTUM), nn.ReLU(inplace=True))


class MobileNetV2CenterNet(HeadsMixin, nn.Module):
    def __init__(self, heads: Dict[str, int], head_conv: int = 64, neck_channels: int = 64):
        super().__init__()
        c = neck_channels
        self.base = MobileNetV2Base()
        self.lateral = nn.ModuleList([_conv_bn_relu(ch, c, 1) for ch in TAP_CHANNELS])
        self.up = nn.ModuleList()
        self.node = nn.ModuleList()
        for _ in range(len(TAPS) - 1):
            up = nn.ConvTranspose2d(c, c, 4, stride=2, padding=1, groups=c, bias=False)
            fill_up_weights(up)
            self.up.append(up)
            self.node.append(nn.Sequential(_conv_bn_relu(c, c, 3, groups=c), _conv_bn_relu(c, c, 1)))
        self._add_heads(heads, c, head_conv)

    def forward(self, x: torch.Tensor) -> Dict[str, torch.Tensor]:
        feats = self.base(x)
        y = self.lateral[-1](feats[-1])
        for i in range(len(feats) - 2, -1, -1):        # stride 16, 8, 4
            y = self.node[i](self.up[i](y) + self.lateral[i](feats[i]))
        return self._run_heads(y)


def load_torchvision_backbone(model: MobileNetV2CenterNet, state_dict: Mapping[str, torch.Tensor]) -> None:
    """Load torchvision mobilenet_v2 ImageNet weights (``features.*``; ``classifier.*`` dropped) strictly."""
    feats = {k: v for k, v in state_dict.items() if k.startswith('features.')}
    model.base.load_state_dict(feats, strict=True)
