"""Benchmark of the tracker core (`rosrun map_tracking bench_tracker`).

The same scenario runs through the C++ core (via the bindings) and through `ReferenceTracker`,
a plain numpy + scipy.optimize.linear_sum_assignment implementation of the same algorithm
(tracker.h: gate, appearance cascade, metric second stage, life cycle, duplicate rule), written
the way deep_sort writes it: one Python object per track, vectorised cost matrices. Both are
timed per update on identical, pre-built inputs; the association results are compared so the
speed-up is between two implementations that agree.
"""
import math
import time

import numpy as np

from map_tracking.tracking import DetectionBatch, SecondStageMetric, Tracker, TrackerConfig

DIM = 128
RATE = 15.0


# ---------------------------------------------------------------------------------------------
# Scenario: n objects walking in a square (one per 6 m^2), bouncing off its walls, all seen by
# one camera at 15 Hz, with 0.05 m noise and 128-d embeddings.
# ---------------------------------------------------------------------------------------------
def make_frames(n, frames, seed=0):
    rng = np.random.default_rng(seed)
    side = math.sqrt(6.0 * n)
    position = np.column_stack([rng.uniform(0, side, n), rng.uniform(0, side, n), np.full(n, 1.0)])
    heading = rng.uniform(-math.pi, math.pi, n)
    speed = rng.uniform(0.3, 1.5, n)
    velocity = np.column_stack([speed * np.cos(heading), speed * np.sin(heading), np.zeros(n)])
    common = rng.normal(size=DIM)
    own = rng.normal(size=(n, DIM))
    bases = 0.55 * common / np.linalg.norm(common) + 0.84 * own / np.linalg.norm(own, axis=1, keepdims=True)
    bases /= np.linalg.norm(bases, axis=1, keepdims=True)
    covariance = np.broadcast_to(np.eye(3) * 0.05 ** 2, (n, 3, 3)).copy()
    out = []
    for k in range(frames):
        position = position + velocity / RATE
        for axis in (0, 1):  # bounce
            low, high = position[:, axis] < 0, position[:, axis] > side
            velocity[low | high, axis] *= -1
            position[:, axis] = np.clip(position[:, axis], 0, side)
        order = rng.permutation(n)  # detections come in no particular order
        noisy = position[order] + rng.normal(0, 0.05, (n, 3))
        emb = bases[order] + 0.3 * rng.normal(size=(n, DIM)) / math.sqrt(DIM)
        emb = (emb / np.linalg.norm(emb, axis=1, keepdims=True)).astype(np.float32)
        out.append((k / RATE, noisy, covariance, emb, order))
    return out


# ---------------------------------------------------------------------------------------------
# The reference: numpy + scipy, same algorithm as src/tracking/tracker.cpp.
# ---------------------------------------------------------------------------------------------
class _RefTrack:
    __slots__ = ('id', 'label', 'mean', 'cov', 'first', 'last_update', 'stamp', 'hits', 'confirmed',
                 'deleted', 'gallery', 'count', 'next', 'camera', 'detector')


class ReferenceTracker:
    def __init__(self, config):
        from scipy.optimize import linear_sum_assignment  # exec/test dependency, benchmark only
        self._lsa = linear_sum_assignment
        self.c = config
        self.tracks = []
        self.next_id = 1
        kalman = config.kalman
        self.q = np.array([kalman.accel_noise_xy, kalman.accel_noise_xy, kalman.accel_noise_z]) ** 2

    def _predict(self, track, t):
        dt = t - track.stamp
        if dt <= 0:
            return
        F = np.eye(6)
        F[:3, 3:] = np.eye(3) * dt
        Q = np.zeros((6, 6))
        idx = np.arange(3)
        Q[idx, idx] = self.q * dt ** 3 / 3
        Q[idx, idx + 3] = Q[idx + 3, idx] = self.q * dt ** 2 / 2
        Q[idx + 3, idx + 3] = self.q * dt
        track.mean = F @ track.mean
        track.cov = F @ track.cov @ F.T + Q
        track.stamp = t

    def _matching(self, cost, max_cost):
        feasible = cost <= max_cost
        rows, cols = self._lsa(np.where(feasible, cost - max_cost, 0.0))
        keep = feasible[rows, cols]
        return rows[keep], cols[keep]

    def _cascade(self, cost_fn, max_cost, tracks, levels, dets):
        matches, unmatched_tracks = [], []
        remaining = list(dets)
        for level in sorted(set(levels)):
            level_tracks = [t for t, l in zip(tracks, levels) if l == level]
            if not remaining:
                unmatched_tracks += level_tracks
                continue
            cost = cost_fn(level_tracks, remaining)
            rows, cols = self._matching(cost, max_cost)
            matches += [(level_tracks[r], remaining[c]) for r, c in zip(rows, cols)]
            taken_rows, taken_cols = set(rows.tolist()), set(cols.tolist())
            unmatched_tracks += [t for r, t in enumerate(level_tracks) if r not in taken_rows]
            remaining = [d for c, d in enumerate(remaining) if c not in taken_cols]
        return matches, unmatched_tracks, remaining

    def update(self, t, camera, detector, label, z, covariances, embeddings):
        """Returns the track id given to each detection (matched, new or duplicate)."""
        c = self.c
        m = len(z)
        # Measurement covariance floor (eigenvalues) and unit embeddings.
        w, v = np.linalg.eigh(covariances)
        R = np.einsum('nij,nj,nkj->nik', v, np.maximum(w, c.measurement_noise_floor ** 2), v)
        unit = embeddings / np.linalg.norm(embeddings, axis=1, keepdims=True)
        for track in self.tracks:
            self._predict(track, t)
        tracks = self.tracks
        nt = len(tracks)
        # Gate (full matrix, as deep_sort's gate_cost_matrix).
        if nt:
            x = np.array([tr.mean[:3] for tr in tracks])
            P = np.array([tr.cov[:3, :3] for tr in tracks])
            S = P[:, None] + R[None]
            y = z[None] - x[:, None]
            d2 = np.einsum('tmi,tmi->tm', y, np.linalg.solve(S, y[..., None])[..., 0])
            same_label = np.array([tr.label == label for tr in tracks])[:, None]
            gate = np.where(same_label & (d2 <= c.second_stage_gating_threshold), d2, np.inf)
        else:
            gate = np.zeros((0, m))
        # Stage 1: appearance cascade over confirmed tracks with a gallery.
        stage = [i for i, tr in enumerate(tracks) if tr.confirmed and tr.count > 0]
        levels = [int(math.floor((t - tracks[i].last_update) / c.cascade_step)) for i in stage]

        def appearance(rows, cols):
            e = unit[cols]
            cost = np.array([1.0 - (tracks[i].gallery[:tracks[i].count] @ e.T).max(axis=0) for i in rows])
            return np.where(gate[np.ix_(rows, cols)] <= c.gating_threshold, cost, np.inf)

        matches, _, _ = self._cascade(appearance, c.max_cosine_distance, stage, levels, range(m))
        matched_tracks = {i for i, _ in matches}
        matched_dets = {j for _, j in matches}
        # Stage 2: metric distance over the rest.
        rest = [i for i in range(nt) if i not in matched_tracks]
        levels = [int(math.floor((t - tracks[i].last_update) / c.cascade_step)) for i in rest]
        euclidean = c.second_stage_metric == SecondStageMetric.EUCLIDEAN

        max2 = c.max_euclidean_distance if euclidean else c.second_stage_gating_threshold
        weight, veto = c.second_stage_appearance_weight, c.second_stage_max_cosine_distance

        def metric(rows, cols):
            g = gate[np.ix_(rows, cols)]
            if euclidean:
                g = np.where(np.isfinite(g), np.linalg.norm(
                    z[cols][None] - np.array([tracks[i].mean[:3] for i in rows])[:, None], axis=2), np.inf)
            g = np.where(g <= max2, g, np.inf)
            if weight > 0.0 or veto < 2.0:     # appearance in the second stage (tracker.h, step 5)
                for r, i in enumerate(rows):
                    if tracks[i].count:
                        cos = 1.0 - (tracks[i].gallery[:tracks[i].count] @ unit[cols].T).max(axis=0)
                        g[r] = np.where(cos <= veto, g[r] + weight * cos, np.inf)
            return g

        more, unmatched_tracks, unmatched_dets = self._cascade(
            metric, max2 + weight * veto, rest, levels, [j for j in range(m) if j not in matched_dets])
        matches += more
        ids = np.zeros(m, dtype=np.int64)
        for i, j in matches:
            tr = tracks[i]
            self._kalman_update(tr, z[j], R[j])
            tr.hits += 1
            tr.last_update = max(tr.last_update, t)
            tr.camera, tr.detector = camera, detector
            if not tr.confirmed and tr.hits >= c.track.n_init:
                tr.confirmed = True
            if tr.count < c.track.nn_budget:
                tr.gallery[tr.count] = unit[j]
                tr.count += 1
            else:
                tr.gallery[tr.next] = unit[j]
                tr.next = (tr.next + 1) % c.track.nn_budget
            ids[j] = tr.id
        for i in unmatched_tracks:
            tr = tracks[i]
            if tr.camera == camera and tr.detector == detector and not tr.confirmed:
                tr.deleted = True
        for j in unmatched_dets:
            best, dup = math.inf, None
            if c.duplicate_time_window > 0:
                for i in range(nt):
                    tr = tracks[i]
                    if tr.deleted or tr.label != label or abs(t - tr.last_update) > c.duplicate_time_window or \
                            (tr.camera == camera and tr.detector == detector):
                        continue
                    dist = np.linalg.norm(z[j] - tr.mean[:3])
                    if not (dist <= c.duplicate_distance or gate[i, j] <= c.gating_threshold) or dist >= best:
                        continue
                    if tr.count > 0 and 1.0 - (tr.gallery[:tr.count] @ unit[j]).max() > c.max_cosine_distance:
                        continue  # appearance veto
                    best, dup = dist, tr
            if dup is not None:
                ids[j] = dup.id
                continue
            ids[j] = self._new_track(t, camera, detector, label, z[j], R[j], unit[j])
        for tr in self.tracks:
            if t - tr.last_update > c.max_age:
                tr.deleted = True
        self.tracks = [tr for tr in self.tracks if not tr.deleted]
        return ids

    @staticmethod
    def _kalman_update(tr, z, R):
        S = tr.cov[:3, :3] + R
        K = np.linalg.solve(S, tr.cov[:3, :]).T
        tr.mean = tr.mean + K @ (z - tr.mean[:3])
        ikh = np.eye(6)
        ikh[:, :3] -= K
        cov = ikh @ tr.cov @ ikh.T + K @ R @ K.T
        tr.cov = 0.5 * (cov + cov.T)

    def _new_track(self, t, camera, detector, label, z, R, unit):
        c = self.c
        tr = _RefTrack()
        tr.id, self.next_id = self.next_id, self.next_id + 1
        tr.label, tr.camera, tr.detector = label, camera, detector
        tr.mean = np.concatenate([z, np.zeros(3)])
        tr.cov = np.zeros((6, 6))
        tr.cov[:3, :3] = R
        tr.cov[3:, 3:] = np.diag([c.kalman.initial_velocity_std_xy ** 2] * 2 + [c.kalman.initial_velocity_std_z ** 2])
        tr.first = tr.last_update = tr.stamp = t
        tr.hits, tr.confirmed, tr.deleted = 1, c.track.n_init <= 1, False
        tr.gallery = np.zeros((c.track.nn_budget, len(unit)))
        tr.gallery[0], tr.count, tr.next = unit, 1, 0
        self.tracks.append(tr)
        return tr.id


# ---------------------------------------------------------------------------------------------
def _frames_for(n, quick):
    """(warm-up, timed) frames: warm-up fills the galleries (nn_budget 100) where affordable."""
    if quick:
        return 5, 10
    return {10: (100, 200), 100: (100, 100), 1000: (20, 5)}.get(n, (20, 10))


def run_size(n, seed=0, quick=False, reference=True, config=None, frames=None):
    """Times both implementations on one scenario (frames: (warm-up, timed), default by size).
    Returns a dict of figures; 'agreement' is the fraction of detections given the same id."""
    # The reference implements the association and life cycle of tracker.h, not the optional rules that this
    # scenario switches off (one camera, no scores, no views: the same-source duplicate rule, n_init_time, the
    # low-score stage, re-identification and the observation-centric recovery).
    config = config or TrackerConfig(reorder_latency=0.0, same_source_duplicate_distance=0.0, n_init_time=0.0,
                                     new_track_min_score=0.0, reid_max_age=0.0, recovery_max_distance=0.0)
    warm, timed = frames or _frames_for(n, quick)
    frames = make_frames(n, warm + timed, seed)
    batches = [DetectionBatch.from_arrays(t, 'cam', 'det', 'person', z, cov, emb) for t, z, cov, emb, _ in frames]
    tracker = Tracker(config)
    cpp_times, cpp_ids = [], []
    for k, batch in enumerate(batches):
        start = time.perf_counter()
        result = tracker.update(batch)
        elapsed = time.perf_counter() - start
        if k >= warm:
            cpp_times.append(elapsed)
        ids = np.zeros(n, dtype=np.int64)
        for o in result.detections:
            ids[o.index] = o.track_id
        cpp_ids.append(ids)
    figures = {'n': n, 'frames': timed, 'gallery': min(warm + timed, config.track.nn_budget),
               'cpp_ms': 1e3 * float(np.median(cpp_times)), 'cpp_p95_ms': 1e3 * float(np.percentile(cpp_times, 95)),
               'tracks': tracker.num_tracks}
    if reference:
        ref = ReferenceTracker(config)
        ref_times, same = [], 0
        for k, (t, z, cov, emb, _) in enumerate(frames):
            start = time.perf_counter()
            ids = ref.update(t, 'cam', 'det', 'person', z, cov, emb)
            elapsed = time.perf_counter() - start
            if k >= warm:
                ref_times.append(elapsed)
            same += int(np.sum(ids == cpp_ids[k]))
        figures['ref_ms'] = 1e3 * float(np.median(ref_times))
        figures['ratio'] = figures['ref_ms'] / figures['cpp_ms']
        figures['agreement'] = same / float(n * len(frames))
    return figures


def run_benchmark(sizes, seed=0, quick=False, reference=True, out=None):
    import sys
    out = out or sys.stdout
    print('bench_tracker: update time per frame (one camera, N objects moving, N detections with '
          f'{DIM}-d embeddings, nn_budget 100); C++ core via bindings vs numpy+scipy reference;\n'
          'times are medians over the timed frames (after the warm-up that fills the galleries), in ms',
          file=out)
    header = f"{'objects':>8} {'frames':>6} {'gallery':>7} {'C++ ms':>9} {'C++ p95':>9} {'numpy ms':>10} " \
             f"{'speed-up':>9} {'same ids':>9}"
    print(header, file=out)
    results = {}
    for n in sizes:
        f = run_size(n, seed=seed, quick=quick, reference=reference)
        results[n] = f
        ref = f"{f['ref_ms']:10.3f} {f['ratio']:8.1f}x {100 * f['agreement']:8.2f}%" if reference else \
            f"{'-':>10} {'-':>9} {'-':>9}"
        print(f"{n:8d} {f['frames']:6d} {f['gallery']:7d} {f['cpp_ms']:9.3f} {f['cpp_p95_ms']:9.3f} {ref}",
              file=out, flush=True)
    if 100 in results:
        f = results[100]
        line = f"at 100 objects: C++ {f['cpp_ms']:.3f} ms per update (target < 1 ms: " \
               f"{'met' if f['cpp_ms'] < 1.0 else 'NOT met'})"
        if reference:
            line += f", numpy {f['ref_ms']:.2f} ms, C++ {f['ratio']:.1f}x faster (target >= 20x: " \
                    f"{'met' if f['ratio'] >= 20 else 'NOT met'})"
        print(line, file=out)
    return 0
