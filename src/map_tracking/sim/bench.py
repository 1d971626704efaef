"""Benchmark of the RGB-D simulator core: render time per camera frame.

    /usr/bin/python3 -m map_tracking.sim.bench [--people 4] [--frames 40]

Prints, per resolution and render_scale, the mean and 90th percentile time of Simulator.render() for one
camera (ray casting, colour, depth noise and holes, ground truth), the world step, and the camera rate two
cameras could sustain on this machine at that cost.
"""
import argparse
import time

import numpy as np

from map_tracking.sim.simulator import SimConfig, Simulator
from map_tracking.sim.world import PeopleConfig


def bench(width, height, scale, people, frames, source, moving):
    cfg = SimConfig(seed=1)
    cfg.people = PeopleConfig(count=people, source=source)
    if moving:      # the background is re-cast every frame (a parked robot's is cached)
        cfg.robot.mode, cfg.robot.waypoints, cfg.robot.speed = 'waypoints', ((4.0, 0.0), (4.0, 1.0)), 0.5
    for c in cfg.cameras:
        c.width, c.height, c.render_scale = width, height, scale
    sim = Simulator(cfg)
    sim.render('front', 0.0)
    render_ms, step_ms = [], []
    for k in range(frames):
        t = (k + 1) / 15.0
        t0 = time.perf_counter()
        sim.step(t)
        t1 = time.perf_counter()
        for cam in sim.camera_names:
            sim.render(cam, t)
            t2 = time.perf_counter()
            render_ms.append(1000.0 * (t2 - t1))
            t1 = t2
        step_ms.append(1000.0 * (t1 - t0) - sum(render_ms[-len(sim.camera_names):]))
    r = np.array(render_ms)
    return r.mean(), np.percentile(r, 90), np.mean(step_ms), sim.people_source


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--people', type=int, default=4)
    parser.add_argument('--frames', type=int, default=40)
    parser.add_argument('--source', default='model', choices=('auto', 'data', 'model'))
    args = parser.parse_args()
    print(f'rgbd simulator render benchmark: {args.people} people, {args.frames} frames x 2 cameras, '
          f'people from {args.source}')
    print(f"{'robot':>7} {'resolution':>10} {'scale':>6} {'render ms/camera':>17} {'p90 ms':>7} {'step ms':>8} "
          f"{'2-camera max Hz':>16}")
    rows = [(moving, w, h, scale) for moving in (False, True) for (w, h) in ((640, 480), (320, 240))
            for scale in (1.0, 0.5)]
    for moving, w, h, scale in rows:
        mean, p90, step, _ = bench(w, h, scale, args.people, args.frames, args.source, moving)
        robot = 'moving' if moving else 'parked'
        print(f'{robot:>7} {w}x{h:<6} {scale:6.2f} {mean:17.1f} {p90:7.1f} {step:8.2f} '
              f'{1000.0 / (2 * mean + step):16.1f}')

if __name__ == '__main__':
    main()
