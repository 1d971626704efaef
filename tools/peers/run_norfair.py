"""norfair on a job of peer_io (run by the norfair venv's python; tools/peers/setup.sh).

norfair's Tracker has no default distance, so each use names one; everything else is the constructor's
default (norfair 2.3.0: hit_counter_max 15, initialization_delay hit_counter_max / 2,
pointwise_hit_counter_max 4, detection_threshold 0, OptimizedKalmanFilterFactory, past_detections_length 4,
no re-ID):
  "image":  each box as its two corners (norfair's 2D box use), distance "iou" (1 - IoU) with threshold
            0.9 -- the values of norfair's own MOTChallenge demo (demos/motmetrics4norfair); that demo's other
            settings (hit counters, the FilterPy filter, camera-motion estimation) are not taken.
  "ground": each detection's foot point on the ground (the job's wx, wy, metres; detections without one are
            left out), distance "euclidean" (metres) with threshold options["distance_threshold"] (the
            benchmark chooses it: map_tracking.benchmark.peers says how).
Per frame, every object ``Tracker.update`` returns (the active ones, matched this frame or not) is written:
its estimate -- the box, or the ground point with the box of its last matched detection.
"""
import numpy as np
from importlib.metadata import version

from norfair import Detection, Tracker

from peer_io import TrackWriter, empty_detections, load_job, read_detections, xyxy

IMAGE = {'distance_function': 'iou', 'distance_threshold': 0.9}


def main() -> int:
    job = load_job()
    dets = read_detections(job['det'])
    for spec in job['trackers']:
        name, options = spec['name'], dict(spec.get('options', {}))
        if name == 'image':
            arguments = {**IMAGE, **options}
        elif name == 'ground':
            if 'distance_threshold' not in options:
                raise SystemExit('run_norfair: tracker "ground" needs options.distance_threshold (metres)')
            arguments = {'distance_function': 'euclidean', **options}
        else:
            raise SystemExit(f'run_norfair: unknown tracker {name!r} (have: image, ground)')
        tracker = Tracker(**arguments)
        out = TrackWriter(spec['out'])
        for frame in job['frames']:
            boxes, scores, ground = dets.get(int(frame), empty_detections())
            detections = []
            for box, s, g, corners in zip(boxes, scores, ground, xyxy(boxes)):
                if name == 'image':
                    detections.append(Detection(points=corners.reshape(2, 2), scores=np.array([s, s]), data=box))
                elif np.isfinite(g).all():
                    detections.append(Detection(points=g.reshape(1, 2), scores=np.array([s]), data=box))
            out.start()
            objects = tracker.update(detections=detections)
            out.end()
            for obj in objects:
                score = float(np.mean(obj.last_detection.scores)) if obj.last_detection.scores is not None else 1.0
                if name == 'image':
                    (x1, y1), (x2, y2) = obj.estimate
                    out.write(frame, obj.id, (x1, y1, x2 - x1, y2 - y1), score)
                else:
                    out.write(frame, obj.id, obj.last_detection.data, score, ground=obj.estimate[0])
        out.close('norfair', version('norfair'), {**arguments, 'defaults': 'every other argument'})
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
