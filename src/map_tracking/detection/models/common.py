"""Pieces shared by the CenterNet architectures: output heads and up-sampling initialisation."""
import math
from typing import Dict

import torch
from torch import nn

BN_MOMENTUM = 0.1
HM_BIAS = -2.19   # official init of the last bias of every head whose name contains 'hm'


def fill_up_weights(up: nn.ConvTranspose2d) -> None:
    """Bilinear-interpolation init of a (depthwise) transposed conv, as the official code does."""
    w = up.weight.data
    f = math.ceil(w.size(2) / 2)
    c = (2 * f - 1 - f % 2) / (2. * f)
    for i in range(w.size(2)):
        for j in range(w.size(3)):
            w[0, 0, i, j] = (1 - math.fabs(i / f - c)) * (1 - math.fabs(j / f - c))
    for ch in range(1, w.size(0)):
        w[ch, 0, :, :] = w[0, 0, :, :]


def make_head(in_channels: int, head_conv: int, classes: int, name: str) -> nn.Sequential:
    """Conv3x3(in->head_conv, bias) -> ReLU -> Conv1x1(head_conv->classes, bias): keys <head>.0/.2."""
    head = nn.Sequential(
        nn.Conv2d(in_channels, head_conv, kernel_size=3, padding=1, bias=True),
        nn.ReLU(inplace=True),
        nn.Conv2d(head_conv, classes, kernel_size=1, stride=1, padding=0, bias=True))
    if 'hm' in name:
        head[-1].bias.data.fill_(HM_BIAS)
    else:
        for m in head.modules():
            if isinstance(m, nn.Conv2d):
                nn.init.normal_(m.weight, std=0.001)
                nn.init.zeros_(m.bias)
    return head


class HeadsMixin:
    """Adds the heads as attributes named after the head (official layout) and applies them."""

    def _add_heads(self, heads: Dict[str, int], in_channels: int, head_conv: int) -> None:
        self.heads = dict(heads)
        for name, classes in self.heads.items():
            setattr(self, name, make_head(in_channels, head_conv, classes, name))

    def _run_heads(self, x: torch.Tensor) -> Dict[str, torch.Tensor]:
        return {name: getattr(self, name)(x) for name in self.heads}
