"""What every peer runner shares: the job file, the detections, the images, the track file.

A runner is run by a peer virtualenv's python (tools/peers/setup.sh), never by the package's: it imports
numpy and its own tracker library only, and this module (found beside it on sys.path). The package side
(map_tracking.benchmark.peers) writes the job and reads the tracks back.

Job (JSON):
    det       MOT detection file: frame, -1, x, y, w, h, score, wx, wy, -1 -- the detections the tracker gets
              (already filtered by the benchmark's min_score, scores already normalised; wx, wy the foot
              point on the ground in metres, -1, -1 where it has none)
    frames    every frame number of the sequence, in order: the tracker is updated once per frame, with no
              detection where the file has none (so tracks age as they do in the sequence)
    fps       frames per second of the updates (the sequence's rate over its kept frames)
    width, height   image size in pixels
    images    folder of the frames (img1/), or null; image_ext its file extension
    trackers  [{"name": ..., "out": track file, "options": {...}}] -- one track file per tracker; options
              are given to the tracker only where a runner documents them (default: none)
Track file (one line per track per frame, written as the tracker returns them at that frame):
    frame, id, x, y, w, h, score, wx, wy, -1      (wx, wy: -1, -1 unless the tracker tracks on the ground)
Beside each track file, <out>.json: the library's version, the tracker's resolved arguments, the seconds
spent inside the tracker's update calls and the frames run.
"""
import json
import sys
import time
from pathlib import Path

import numpy as np


def load_job(argv=None) -> dict:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 1:
        raise SystemExit(f'usage: {Path(sys.argv[0]).name} JOB.json')
    with open(argv[0]) as f:
        return json.load(f)


def read_detections(path):
    """frame -> (boxes (N, 4) x, y, w, h, scores (N,), ground (N, 2) m with NaN where unknown)."""
    rows = np.loadtxt(path, delimiter=',', ndmin=2) if Path(path).stat().st_size else np.zeros((0, 10))
    out = {}
    for f in np.unique(rows[:, 0]).astype(int) if len(rows) else []:
        r = rows[rows[:, 0] == f]
        ground = r[:, 7:9].astype(float).copy()
        ground[(ground == -1).all(axis=1)] = np.nan
        out[int(f)] = (r[:, 2:6].astype(float), r[:, 6].astype(float), ground)
    return out


def empty_detections():
    return np.zeros((0, 4)), np.zeros(0), np.zeros((0, 2))


def load_image(job: dict, frame: int):
    """The frame's image as the trackers expect it (uint8 HWC BGR), or None without an image folder."""
    if not job.get('images'):
        return None
    import cv2
    path = Path(job['images']) / f'{int(frame):06d}{job.get("image_ext", ".jpg")}'
    img = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if img is None:
        raise FileNotFoundError(f'{path}: no image')
    return img


class TrackWriter:
    """A track file written frame by frame, and its .json summary."""

    def __init__(self, path):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.f = open(self.path, 'w')
        self.seconds = 0.0
        self.frames = 0
        self._t0 = None

    def start(self):
        """Call right before the tracker's update: the time to its end() counts as the tracker's."""
        self._t0 = time.perf_counter()

    def end(self):
        self.seconds += time.perf_counter() - self._t0
        self.frames += 1

    def write(self, frame: int, track_id: int, box_xywh, score: float = 1.0, ground=None):
        x, y, w, h = (float(v) for v in box_xywh)
        wx, wy = (-1.0, -1.0) if ground is None else (float(ground[0]), float(ground[1]))
        self.f.write(f'{int(frame)},{int(track_id)},{x:.2f},{y:.2f},{w:.2f},{h:.2f},{float(score):.4f},'
                     f'{wx:.4f},{wy:.4f},-1\n')

    def close(self, library: str, version: str, arguments: dict, **extra):
        self.f.close()
        meta = {'library': library, 'version': version, 'arguments': arguments, 'tracker_seconds': self.seconds,
                'frames': self.frames, **extra}
        Path(str(self.path) + '.json').write_text(json.dumps(meta, indent=1, default=str) + '\n')


def xyxy(boxes_xywh):
    b = np.asarray(boxes_xywh, float).reshape(-1, 4)
    return np.concatenate([b[:, :2], b[:, :2] + b[:, 2:]], axis=1)


def xywh(box_xyxy):
    x1, y1, x2, y2 = (float(v) for v in box_xyxy[:4])
    return x1, y1, x2 - x1, y2 - y1
