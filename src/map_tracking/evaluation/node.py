"""rospy adapter of the online MOT evaluator (parameters: config/mot_evaluator.yaml; entry: scripts/mot_evaluator).

Subscribes ``ground_truth`` and ``tracks`` (map_tracking/Tracks, both in the map frame) and scores the tracks
with map_tracking.evaluation.online (pairing, what counts: see that module). Publishes ``~summary``
(std_msgs/String) every ``~summary_period`` s; after ``~duration`` s of ROS (sim) time, or on shutdown, prints
the metrics and the achieved rate of every topic of ``~rate_topics`` and writes ``metrics.txt``,
``metrics.json`` and ``trajectories.png`` to ``~output_dir``. With ``~duration`` > 0 it then shuts down
(launch it with required="true" to end a demo).
"""
import json
import os
import sys
import threading
import time

import rospy
from std_msgs.msg import String

from map_tracking.msg import Tracks
from map_tracking.rosnode import run_node

from .online import (MOT_EVALUATOR_PARAMS, OnlineEvalConfig, OnlineEvaluation, RateMeter, format_report,
                     plot_trajectories)

THROTTLE_S = 5.0


class MotEvaluatorNode:
    def __init__(self):
        names = MOT_EVALUATOR_PARAMS.names
        v = MOT_EVALUATOR_PARAMS.read({k: rospy.get_param('~' + k) for k in names if rospy.has_param('~' + k)})
        self.duration, self.output_dir = v['duration'], v['output_dir']
        period, rate_topics = v['summary_period'], v['rate_topics']
        config = OnlineEvalConfig(max_distance=v['max_distance'], max_gap=v['max_gap'],
                                  confirmed_only=v['confirmed_only'], ignore_invisible=v['ignore_invisible'])
        self.eval = OnlineEvaluation(config)
        self.lock = threading.Lock()
        self.done = False
        self.bad_messages = 0
        self.start = None
        self.summary_pub = rospy.Publisher('~summary', String, queue_size=1, latch=True)
        self.gt_sub = rospy.Subscriber('ground_truth', Tracks, self._on_ground_truth, queue_size=50)
        self.tracks_sub = rospy.Subscriber('tracks', Tracks, self._on_tracks, queue_size=50)
        # Rates: raw (not deserialised) subscriptions; a topic this node already reads typed is counted in its
        # callback instead (rospy keeps one subscription type per topic and process).
        self.rates = {}
        self.rate_subs = []
        typed = {self.gt_sub.resolved_name, self.tracks_sub.resolved_name}
        for topic in rate_topics:
            name = rospy.resolve_name(topic)
            meters = self.rates[name] = (RateMeter(), RateMeter())   # ROS (sim) time, wall time
            if name not in typed:
                self.rate_subs.append(rospy.Subscriber(topic, rospy.AnyMsg, self._tick, callback_args=meters,
                                                       queue_size=50))
        self.timer = rospy.Timer(rospy.Duration(period), self._periodic, reset=True)
        self.end_timer = rospy.Timer(rospy.Duration(0.1), self._check_end, reset=True) if self.duration else None
        rospy.on_shutdown(self.finish)
        rospy.loginfo('mot_evaluator: %s vs %s, %.1f m, duration %s, output %s', self.gt_sub.resolved_name,
                      self.tracks_sub.resolved_name, config.max_distance,
                      f'{self.duration:.1f} s' if self.duration else 'until shutdown', self.output_dir)

    @staticmethod
    def _tick(_msg, meters):
        meters[0].tick(rospy.get_time())
        meters[1].tick(time.monotonic())

    def _count(self, topic: str) -> None:
        meters = self.rates.get(topic)
        if meters:
            self._tick(None, meters)

    def _on_ground_truth(self, msg: Tracks) -> None:
        self._count(self.gt_sub.resolved_name)
        ids = [t.id for t in msg.tracks]
        xyz = [(t.position.x, t.position.y, t.position.z) for t in msg.tracks]
        visible = [bool(t.last_camera) for t in msg.tracks]
        self._feed(self.eval.add_ground_truth, msg, ids, xyz, visible)

    def _on_tracks(self, msg: Tracks) -> None:
        self._count(self.tracks_sub.resolved_name)
        ids = [t.id for t in msg.tracks]
        xyz = [(t.position.x, t.position.y, t.position.z) for t in msg.tracks]
        confirmed = [t.state == t.CONFIRMED for t in msg.tracks]   # the tracker's output rule (msg/Track.msg)
        self._feed(self.eval.add_tracks, msg, ids, xyz, confirmed)

    def _feed(self, add, msg, *args) -> None:
        with self.lock:
            if self.done:
                return
            try:
                add(msg.header.stamp.to_sec(), *args)
            except ValueError as e:   # bad input: say so, never crash
                self.bad_messages += 1
                rospy.logwarn_throttle(THROTTLE_S, f'mot_evaluator: message dropped: {e}')

    def _periodic(self, _event=None) -> None:
        with self.lock:
            line = self.eval.summary_line()
        self.summary_pub.publish(String(data=line))
        rospy.loginfo('mot_evaluator: %s', line)

    def _check_end(self, _event=None) -> None:
        now = rospy.get_time()
        if self.start is None:
            if now > 0:
                self.start = now
            return
        if now - self.start >= self.duration and not self.done:
            self.finish()
            rospy.signal_shutdown('mot_evaluator: duration reached')

    def report(self) -> str:
        rates = {t: (m[0].rate, m[1].rate, m[0].count) for t, m in self.rates.items()}
        skipped = ', '.join(f'{k}: {v}' for k, v in sorted(self.eval.skipped.items())) or 'none'
        extra = (f'Track messages evaluated {self.eval.evaluated}, skipped ({skipped}); hypotheses ignored near '
                 f'invisible people {self.eval.ignored_hypotheses}; bad messages {self.bad_messages}')
        return format_report(self.eval.result(), rates, extra)

    def finish(self) -> None:
        with self.lock:
            if self.done:
                return
            self.done = True
            self.eval.flush()
            text = self.report()
            result = self.eval.result()
            try:
                os.makedirs(self.output_dir, exist_ok=True)
                summary = {k: (float(v) if isinstance(v, float) else int(v)) for k, v in result.summary().items()}
                summary['rates_hz_sim'] = {t: m[0].rate for t, m in self.rates.items()}
                summary['rates_hz_wall'] = {t: m[1].rate for t, m in self.rates.items()}
                # Each file appears whole (written aside, then renamed), the plot first and metrics.json
                # last: a reader that sees a fresh metrics.json finds the other two complete.
                png = os.path.join(self.output_dir, 'trajectories.png')
                backend = plot_trajectories(png[:-len('.png')] + '.part.png', self.eval.gt_paths,
                                            self.eval.track_paths)
                os.replace(png[:-len('.png')] + '.part.png', png)
                for name, write in (('metrics.txt', lambda f: f.write(text + '\n')),
                                    ('metrics.json', lambda f: json.dump(summary, f, indent=1, default=str))):
                    path = os.path.join(self.output_dir, name)
                    with open(path + '.part', 'w') as f:
                        write(f)
                    os.replace(path + '.part', path)
                text += f'\nWrote {self.output_dir}/metrics.txt, metrics.json and trajectories.png ({backend})'
            except (OSError, ValueError) as e:
                text += f'\nCould not write the results to {self.output_dir}: {e}'
        print(text, flush=True)


def main(argv=None) -> int:
    return run_node('mot_evaluator', MotEvaluatorNode, (ValueError,), argv)


if __name__ == '__main__':
    sys.exit(main())
