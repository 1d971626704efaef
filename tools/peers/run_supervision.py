"""supervision's ByteTrack on a job of peer_io (run by the norfair venv's python; tools/peers/setup.sh).

Tracker: ``sv.ByteTrack(frame_rate=job fps)`` -- every other argument at its default (supervision 0.30.9:
track_activation_threshold 0.25, lost_track_buffer 30, minimum_matching_threshold 0.8,
minimum_consecutive_frames 1); the frame rate is the sequence's, not a choice. Per frame, the detections it
returns from ``update_with_detections`` (the detection boxes it assigned a track id) are written as they
are. Tracker name in the job: "bytetrack".
"""
import numpy as np
import supervision as sv

from peer_io import TrackWriter, empty_detections, load_job, read_detections, xyxy


def main() -> int:
    job = load_job()
    dets = read_detections(job['det'])
    for spec in job['trackers']:
        if spec['name'] != 'bytetrack':
            raise SystemExit(f'run_supervision: unknown tracker {spec["name"]!r} (have: bytetrack)')
        arguments = {'frame_rate': float(job['fps']), **spec.get('options', {})}
        tracker = sv.ByteTrack(**arguments)
        out = TrackWriter(spec['out'])
        for frame in job['frames']:
            boxes, scores, _ = dets.get(int(frame), empty_detections())
            d = sv.Detections(xyxy=xyxy(boxes).astype(np.float32), confidence=scores.astype(np.float32),
                              class_id=np.zeros(len(boxes), int))
            out.start()
            tracked = tracker.update_with_detections(d)
            out.end()
            for box, tid, score in zip(tracked.xyxy, tracked.tracker_id, tracked.confidence):
                out.write(frame, tid, (box[0], box[1], box[2] - box[0], box[3] - box[1]), score)
        out.close('supervision', sv.__version__, {**arguments, 'defaults': 'every other argument'})
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
