"""Registry of the detector configurations: architecture builders, task heads, official weights.

``build_model(model, task, num_classes)`` returns an ``nn.Module`` whose forward maps a normalised
NCHW batch to a dict head name -> raw logits at output stride 4 (the official code returns ``[dict]``).
"""
from dataclasses import dataclass
from typing import Callable, Dict, Optional, Tuple

from torch import nn

from .dla import DLASeg
from .mobilenet import MobileNetV2CenterNet
from .resnet_dcn import PoseResNetDCN

TASKS = ('ctdet', 'multi_pose')
NUM_JOINTS = 17
DOWN_RATIO = 4


def task_heads(task: str, num_classes: Optional[int] = None) -> Dict[str, int]:
    """Heads in official insertion order (update_dataset_info_and_set_heads)."""
    if task == 'ctdet':
        return {'hm': 80 if num_classes is None else num_classes, 'wh': 2, 'reg': 2}
    if task == 'multi_pose':
        return {'hm': 1 if num_classes is None else num_classes, 'wh': 2, 'hps': 2 * NUM_JOINTS, 'reg': 2,
                'hm_hp': NUM_JOINTS, 'hp_offset': 2}
    raise ValueError(f'task {task!r}: expected one of {TASKS}')


@dataclass(frozen=True)
class OfficialWeights:
    file: str              # released file name
    url: str               # where users download it (CenterNet MODEL_ZOO, Google Drive)
    epoch: Optional[int]   # epoch stored in the released file, where seen in public logs
    sha256: Optional[str] = None   # unknown: not published upstream


_ZOO = 'https://github.com/xingyizhou/CenterNet/blob/master/readme/MODEL_ZOO.md'


def _gdrive(file_id: str) -> str:
    return f'https://drive.google.com/open?id={file_id} (listed in {_ZOO})'


@dataclass(frozen=True)
class ArchSpec:
    name: str
    build: Callable[..., nn.Module]      # build(heads, head_conv, dcn_backend) -> module
    head_conv: int
    bench_input_size: int                # default input for bench_detector
    official: Dict[str, OfficialWeights]  # task -> released weights
    unused_keys: Tuple[str, ...] = ()    # state_dict keys forward() never uses (may be absent in files)
    description: str = ''


ARCHS: Dict[str, ArchSpec] = {
    'resdcn18': ArchSpec(
        'resdcn18', lambda heads, head_conv, dcn_backend: PoseResNetDCN(18, heads, head_conv, dcn_backend),
        head_conv=64, bench_input_size=512,
        official={'ctdet': OfficialWeights('ctdet_coco_resdcn18.pth', _gdrive('1RtFps3kQAyLjQyzCao7pPDclOBQ64Vyp'),
                                           None)},
        description='ResNet-18 + DCN up-sampling (official resdcn_18, BBox-ResNet-18)'),
    'dla34': ArchSpec(
        'dla34', lambda heads, head_conv, dcn_backend: DLASeg(heads, head_conv, dcn_backend=dcn_backend),
        head_conv=256, bench_input_size=512,
        official={'ctdet': OfficialWeights('ctdet_coco_dla_2x.pth', _gdrive('18Q3fzzAsha_3Qid6mn4jcIFPeOGUaj1d'), 230),
                  'multi_pose': OfficialWeights('multi_pose_dla_3x.pth',
                                                _gdrive('1mC2PAQT_RuHi_9ZMZgkt4rg7BSY2_Lkd'), None)},
        unused_keys=DLASeg.UNUSED_KEYS,
        description='DLA-34 + DCN IDA up-sampling (official dla_34, BBox-/Pose-DLA-34)'),
    'mobilenetv2': ArchSpec(
        'mobilenetv2', lambda heads, head_conv, dcn_backend: MobileNetV2CenterNet(heads, head_conv),
        head_conv=64, bench_input_size=384, official={},
        description='MobileNetV2 (torchvision features layout) + plain-conv up-sampling; our own weights'),
}


def arch_spec(model: str) -> ArchSpec:
    if model not in ARCHS:
        raise ValueError(f'model {model!r}: expected one of {tuple(ARCHS)}')
    return ARCHS[model]


def build_model(model: str, task: str = 'ctdet', num_classes: Optional[int] = None,
                head_conv: Optional[int] = None, dcn_backend: str = 'auto') -> nn.Module:
    spec = arch_spec(model)
    heads = task_heads(task, num_classes)
    net = spec.build(heads, spec.head_conv if head_conv is None else head_conv, dcn_backend)
    net.arch_name = model
    net.task = task
    net.unused_keys = spec.unused_keys
    return net


def official_weights(model: str, task: str) -> Optional[OfficialWeights]:
    return arch_spec(model).official.get(task)
