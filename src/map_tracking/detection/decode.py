"""Decoding of CenterNet outputs, with the semantics of the official ``models/decode.py``.

All functions take raw network outputs for a batch (heatmaps already through sigmoid) on the output
grid (stride 4) and return tensors on that grid; ``transform_preds`` maps them to original pixels.
- peaks: 3x3 max-pool suppression, keep pixels equal to the local max;
- top-K: first the top K per class, then the top K over all classes;
- box: centre = integer peak + reg, bbox = centre -/+ wh/2;
- multi_pose: regressed joints = integer peak + hps; each is replaced by the nearest hm_hp peak
  (top-K per joint, + hp_offset) when that peak has score >= 0.1, lies inside the box and is within
  0.3 * max(box w, box h).
"""
from typing import Optional, Tuple

import torch
import torch.nn.functional as F

KEYPOINT_THRESH = 0.1   # official hm_hp peak threshold


def nms(heat: torch.Tensor, kernel: int = 3) -> torch.Tensor:
    hmax = F.max_pool2d(heat, (kernel, kernel), stride=1, padding=(kernel - 1) // 2)
    return heat * (hmax == heat).to(heat.dtype)


def gather_feat(feat: torch.Tensor, inds: torch.Tensor) -> torch.Tensor:
    """feat [B, C, H, W], inds [B, K] (flat y*W+x) -> [B, K, C]."""
    b, c = feat.shape[:2]
    flat = feat.reshape(b, c, -1)
    return flat.gather(2, inds.unsqueeze(1).expand(b, c, inds.shape[1])).permute(0, 2, 1)


def topk_channel(scores: torch.Tensor, k: int):
    """Per-channel top-K: scores/inds/ys/xs [B, C, k]."""
    b, c, h, w = scores.shape
    k = min(k, h * w)
    s, inds = torch.topk(scores.reshape(b, c, -1), k)
    ys = torch.div(inds, w, rounding_mode='floor').to(scores.dtype)
    xs = (inds % w).to(scores.dtype)
    return s, inds, ys, xs


def topk(scores: torch.Tensor, k: int):
    """Top-K per class then over all classes: score, flat index, class, y, x, each [B, K']."""
    b, c, h, w = scores.shape
    s_c, inds_c, ys_c, xs_c = topk_channel(scores, k)          # [B, C, kc]
    kc = s_c.shape[2]
    k = min(k, c * kc)
    s, ind = torch.topk(s_c.reshape(b, -1), k)
    clses = torch.div(ind, kc, rounding_mode='floor')
    inds = inds_c.reshape(b, -1).gather(1, ind)
    ys = ys_c.reshape(b, -1).gather(1, ind)
    xs = xs_c.reshape(b, -1).gather(1, ind)
    return s, inds, clses, ys, xs


def _boxes(xs, ys, inds, wh, reg):
    if reg is not None:
        r = gather_feat(reg, inds)
        cx, cy = xs + r[..., 0], ys + r[..., 1]
    else:
        cx, cy = xs + 0.5, ys + 0.5
    size = gather_feat(wh, inds)
    return torch.stack([cx - size[..., 0] / 2, cy - size[..., 1] / 2,
                        cx + size[..., 0] / 2, cy + size[..., 1] / 2], dim=2)


def ctdet_decode(heat: torch.Tensor, wh: torch.Tensor, reg: Optional[torch.Tensor] = None, k: int = 100
                 ) -> Tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """heat (sigmoid) [B, C, H, W] -> boxes [B, K, 4] (grid units), scores [B, K], classes [B, K] (long)."""
    scores, inds, clses, ys, xs = topk(nms(heat), k)
    return _boxes(xs, ys, inds, wh, reg), scores, clses


def multi_pose_decode(heat: torch.Tensor, wh: torch.Tensor, kps: torch.Tensor,
                      reg: Optional[torch.Tensor] = None, hm_hp: Optional[torch.Tensor] = None,
                      hp_offset: Optional[torch.Tensor] = None, k: int = 100):
    """-> boxes [B, K, 4], scores [B, K], classes [B, K], keypoints [B, K, J, 2], keypoint scores [B, K, J].

    Keypoint score (not produced by the official code, which reports visibility 1): the hm_hp peak
    score where the joint snapped to a peak, else the hm_hp value at the cell of the regressed joint
    (0 outside the grid). Without hm_hp, the detection score.
    """
    b, _, h, w = heat.shape
    j = kps.shape[1] // 2
    scores, inds, clses, ys, xs = topk(nms(heat), k)
    kk = scores.shape[1]
    joints = gather_feat(kps, inds).reshape(b, kk, j, 2).clone()
    joints[..., 0] += xs.unsqueeze(2)
    joints[..., 1] += ys.unsqueeze(2)
    boxes = _boxes(xs, ys, inds, wh, reg)
    if hm_hp is None:
        return boxes, scores, clses, joints, scores.unsqueeze(2).expand(b, kk, j).clone()

    # Score of the hm_hp map at the regressed joint's cell.
    gx = joints[..., 0].round().long()
    gy = joints[..., 1].round().long()
    inside = (gx >= 0) & (gx < w) & (gy >= 0) & (gy < h)
    flat = (gy.clamp(0, h - 1) * w + gx.clamp(0, w - 1))                     # [B, K, J]
    hp_flat = hm_hp.reshape(b, j, -1)
    reg_score = hp_flat.gather(2, flat.permute(0, 2, 1)).permute(0, 2, 1) * inside.to(hm_hp.dtype)

    hm_score, hm_inds, hm_ys, hm_xs = topk_channel(nms(hm_hp), k)            # [B, J, P]
    p = hm_score.shape[2]
    if hp_offset is not None:
        off = gather_feat(hp_offset, hm_inds.reshape(b, -1)).reshape(b, j, p, 2)
        hm_xs = hm_xs + off[..., 0]
        hm_ys = hm_ys + off[..., 1]
    else:
        hm_xs, hm_ys = hm_xs + 0.5, hm_ys + 0.5
    valid = hm_score > KEYPOINT_THRESH
    hm_score = torch.where(valid, hm_score, torch.full_like(hm_score, -1.0))
    hm_xs = torch.where(valid, hm_xs, torch.full_like(hm_xs, -10000.0))
    hm_ys = torch.where(valid, hm_ys, torch.full_like(hm_ys, -10000.0))
    peaks = torch.stack([hm_xs, hm_ys], dim=-1)                                # [B, J, P, 2]
    reg_j = joints.permute(0, 2, 1, 3)                                        # [B, J, K, 2]
    dist = ((reg_j.unsqueeze(3) - peaks.unsqueeze(2)) ** 2).sum(-1).sqrt()    # [B, J, K, P]
    min_dist, min_ind = dist.min(dim=3)                                       # [B, J, K]
    near_score = hm_score.gather(2, min_ind)                                  # [B, J, K]
    near = peaks.gather(2, min_ind.unsqueeze(-1).expand(b, j, kk, 2))         # [B, J, K, 2]
    l, t, r, bt = (boxes[..., i].unsqueeze(1) for i in range(4))              # [B, 1, K]
    reject = ((near[..., 0] < l) | (near[..., 0] > r) | (near[..., 1] < t) | (near[..., 1] > bt)
              | (near_score < KEYPOINT_THRESH) | (min_dist > torch.max(bt - t, r - l) * 0.3))
    snapped = ~reject
    out = torch.where(snapped.unsqueeze(-1), near, reg_j).permute(0, 2, 1, 3).contiguous()
    kp_score = torch.where(snapped, near_score, reg_score.permute(0, 2, 1)).permute(0, 2, 1).contiguous()
    return boxes, scores, clses, out, kp_score
