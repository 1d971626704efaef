"""Scripted, seeded scenarios through the tracker bindings (issue 3, section 5).

Each scenario is geometric: people move on scripted paths in the map frame, cameras see them
through a field of view, detections get realistic noise (lateral and depth noise growing with
distance, in the camera's axes) and 128-d appearance embeddings. Every detection carries its
ground-truth person, so id switches are counted exactly from the tracker's association results.
Batches of several cameras reach the tracker out of order, through its reorder buffer.

Scenarios: (a) two people crossing behind an occluder for 1 s (and turning back behind it);
(b) a person walking from the front camera's view to the back camera's through a 2 s blind
spot; (c) the robot turning on the spot among standing people; (d) two overlapping cameras
seeing the same people. Negative controls show the scenarios can fail: the same scenes with
appearance, memory or the duplicate rule taken away do produce id switches or extra tracks.
"""
import math

import numpy as np
import pytest

try:
    from map_tracking.tracking import (AssociationOutcome, Detection, DetectionBatch, Tracker,
                                       TrackerConfig, TrackStatus)
    from map_tracking.tracking.config import tracker_config
except ImportError as error:  # not built, or devel/setup.bash not sourced
    pytest.skip(f'map_tracking.tracking bindings not importable ({error}); build the workspace '
                f'and source devel/setup.bash', allow_module_level=True)

RATE = 15.0  # Hz, every camera
DIM = 128


class IdSwitchCounter:
    """Counts identity switches from (ground truth, track id) associations, MOT style.

    A switch is a person whose track id changes, or a track id that moves to another person
    (counted once per association event)."""

    def __init__(self):
        self.last_track = {}
        self.owner = {}
        self.switches = 0
        self.events = []

    def observe(self, stamp, person, track_id):
        switched = (person in self.last_track and self.last_track[person] != track_id) or \
                   (track_id in self.owner and self.owner[track_id] != person)
        if switched:
            self.switches += 1
            self.events.append((round(stamp, 3), person, self.last_track.get(person), track_id))
        self.last_track[person] = track_id
        self.owner[track_id] = person


def appearance_bank(rng, n, similarity=0.5):
    """n unit embeddings with pairwise cosine similarity about `similarity` (distance 1 - it)."""
    common = rng.normal(size=DIM)
    own = rng.normal(size=(n, DIM))
    bases = math.sqrt(similarity) * common / np.linalg.norm(common) + \
        math.sqrt(1 - similarity) * own / np.linalg.norm(own, axis=1, keepdims=True)
    return bases / np.linalg.norm(bases, axis=1, keepdims=True)


def observed_embedding(rng, base, noise=0.3):
    e = base + noise * rng.normal(size=DIM) / math.sqrt(DIM)
    return (e / np.linalg.norm(e)).astype(np.float32)


class Camera:
    """A camera on the robot: position (m) and heading (rad) in the map, horizontal field of view."""

    def __init__(self, name, position, yaw, fov_deg=70.0, max_range=8.0, phase=0.0, first_view_error=0.0):
        self.name, self.position, self.yaw = name, np.asarray(position, float), yaw
        self.half_fov = math.radians(fov_deg) / 2
        self.max_range, self.phase = max_range, phase
        # Depth error (m) of the first view of each person (seen at the image edge, partly
        # occluded, its depth taken from what is behind).
        self.first_view_error = first_view_error
        self.seen = set()

    def sees(self, p):
        d = p[:2] - self.position[:2]
        bearing = math.atan2(d[1], d[0]) - self.yaw
        bearing = math.atan2(math.sin(bearing), math.cos(bearing))
        return abs(bearing) <= self.half_fov and 0.3 < np.linalg.norm(d) <= self.max_range

    def measure(self, rng, p, yaw_jitter=0.0, person=None):
        """Noisy map-frame position and covariance: depth noise grows with the square of the
        distance along the viewing ray, lateral noise linearly (RealSense-like)."""
        d = p - self.position
        distance = np.linalg.norm(d[:2])
        ray = math.atan2(d[1], d[0]) + rng.normal(0.0, yaw_jitter) if yaw_jitter else math.atan2(d[1], d[0])
        c, s = math.cos(ray), math.sin(ray)
        rot = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
        std = np.array([0.02 + 0.01 * distance ** 2, 0.02 + 0.01 * distance, 0.03])
        along_ray = np.array([distance, 0.0, d[2]])
        if person is not None and person not in self.seen:
            self.seen.add(person)
            along_ray[0] += self.first_view_error
        noisy = self.position + rot @ (along_ray + rng.normal(size=3) * std)
        return noisy, rot @ np.diag(std ** 2) @ rot.T


class Scenario:
    """Feeds a tracker camera batch by camera batch and records the associations."""

    def __init__(self, config=None, seed=0, use_appearance=True, arrival_jitter=0.03):
        self.tracker = Tracker(config or TrackerConfig())
        self.rng = np.random.default_rng(seed)
        self.use_appearance = use_appearance
        self.arrival_jitter = arrival_jitter
        self.truth = {}      # (camera, stamp, index) -> person
        self.counter = IdSwitchCounter()
        self.pending = []    # (arrival time, batch)
        self.outcomes = []

    def frame(self, stamp, camera, people, bases, visible=lambda person, p: True, yaw_jitter=0.0):
        detections = []
        for person, p in people.items():
            if not camera.sees(p) or not visible(person, p):
                continue
            position, covariance = camera.measure(self.rng, p, yaw_jitter, person)
            embedding = observed_embedding(self.rng, bases[person]) if self.use_appearance else []
            index = len(detections)
            detections.append(Detection(position, covariance, 'person', embedding, index=index))
            self.truth[(camera.name, round(stamp, 6), index)] = person
        batch = DetectionBatch(stamp, camera.name, 'bbox', detections)
        # Transport and detector latency: batches of several cameras arrive out of order.
        self.pending.append((stamp + 0.02 + self.rng.uniform(0, self.arrival_jitter), batch))

    def run_until(self, now):
        self.pending.sort(key=lambda item: item[0])
        while self.pending and self.pending[0][0] <= now:
            _, batch = self.pending.pop(0)
            assert self.tracker.add_batch(batch), 'no batch may be late with this jitter'
        self._record(self.tracker.process(now))

    def finish(self):
        for _, batch in sorted(self.pending, key=lambda item: item[0]):
            self.tracker.add_batch(batch)
        self.pending = []
        self._record(self.tracker.flush())

    def _record(self, result):
        for o in result.detections:
            assert o.outcome != AssociationOutcome.INVALID, o.reason
            person = self.truth[(o.camera, round(o.stamp, 6), o.index)]
            self.outcomes.append((o.stamp, person, o.outcome, o.track_id))
            self.counter.observe(o.stamp, person, o.track_id)


def crossing(seed, use_appearance, turn_back):
    """Two people walk towards each other on lanes 0.4 m apart, 4 m in front of a static robot,
    and meet behind an occluder that hides |y| < 0.6 m: 1 s of occlusion each at 1.2 m/s. With
    turn_back they both turn round behind it, so each reappears where the other was heading.
    Turning round in a second is a manoeuvre: the tracker runs with the acceleration noise of one,
    1.5 m/s^2 (config/tracker.yaml's 0.5, chosen on walkers who mostly go straight, lets one of
    three seeds swap briefly: the re-found track's velocity still points the old way and the noisy
    depth 4 m out falls outside its gate)."""
    camera = Camera('front', [0, 0, 1.0], 0.0)
    bases = appearance_bank(np.random.default_rng(100 + seed), 2)
    scenario = Scenario(config=tracker_config(accel_noise_xy=1.5), seed=seed, use_appearance=use_appearance)
    speed, duration = 1.2, 5.0
    for k in range(int(duration * RATE)):
        t = k / RATE
        # Person 0 walks +y from y=-3, person 1 walks -y from y=+3, meeting at y=0 at t=2.5 s.
        s = -3.0 + speed * t
        if turn_back and t > 2.5:
            s = -3.0 + speed * (5.0 - t)  # mirrored: back the way they came
        people = {0: np.array([4.0, s, 1.0]), 1: np.array([4.4, -s, 1.0])}
        scenario.frame(t, camera, people, bases, visible=lambda person, p: abs(p[1]) >= 0.6)
        scenario.run_until(t)
    scenario.finish()
    return scenario


@pytest.mark.parametrize('seed', [0, 1, 2])
def test_two_people_crossing_behind_an_occluder_keep_their_ids(seed):
    scenario = crossing(seed, use_appearance=True, turn_back=False)
    assert scenario.counter.switches == 0, scenario.counter.events
    confirmed = scenario.tracker.tracks(confirmed_only=True)
    assert len(confirmed) == 2
    assert scenario.tracker.stats.tracks_created == 2
    # They reappeared after the occlusion and were matched, not re-created.
    late = {person for stamp, person, outcome, _ in scenario.outcomes
            if stamp > 3.2 and outcome == AssociationOutcome.MATCHED}
    assert late == {0, 1}


@pytest.mark.parametrize('seed', [0, 1, 2])
def test_people_turning_back_behind_the_occluder_keep_their_ids_by_appearance(seed):
    scenario = crossing(seed, use_appearance=True, turn_back=True)
    assert scenario.counter.switches == 0, scenario.counter.events
    assert len(scenario.tracker.tracks(confirmed_only=True)) == 2


def test_negative_control_motion_alone_swaps_people_who_turn_back():
    """Without embeddings the motion model must get the turn-back scene wrong: proof that the
    previous test depends on appearance and can fail."""
    switches = [crossing(seed, use_appearance=False, turn_back=True).counter.switches for seed in range(3)]
    assert all(s > 0 for s in switches), switches


def front_to_back(seed, config=None, use_appearance=True):
    """A person walks past the robot on a line 0.84 m to its side at 1.2 m/s, from the front
    camera's view (70 deg) through a 2 s blind spot into the back camera's view. A second person
    stands in the back camera's view to give the tracker something to confuse it with."""
    front = Camera('front', [0.1, 0, 1.2], 0.0)
    back = Camera('back', [-0.1, 0, 1.2], math.pi, phase=0.021)
    bases = appearance_bank(np.random.default_rng(200 + seed), 2)
    scenario = Scenario(config=config, seed=seed, use_appearance=use_appearance)
    half = math.radians(35.0)
    lateral = 1.2 * math.tan(half)  # blind between x = +1.3 and x = -1.3 (cameras at +-0.1)
    for k in range(int(8.0 * RATE)):
        for camera in (front, back):
            t = k / RATE + camera.phase
            people = {0: np.array([4.6 - 1.2 * t, lateral, 1.0]), 1: np.array([-5.0, -1.5, 1.0])}
            scenario.frame(t, camera, people, bases)
        scenario.run_until(k / RATE + 0.03)
    scenario.finish()
    return scenario


@pytest.mark.parametrize('seed', [0, 1, 2])
def test_person_walking_from_front_to_back_camera_through_a_blind_spot_keeps_the_id(seed):
    scenario = front_to_back(seed)
    walker = [(stamp, outcome, track) for stamp, person, outcome, track in scenario.outcomes if person == 0]
    front_stamps = [s for s, _, _ in walker if s < 4.0]
    back_stamps = [s for s, _, _ in walker if s > 4.0]
    assert front_stamps and back_stamps
    gap = min(back_stamps) - max(front_stamps)
    assert 1.8 < gap < 2.4, f'the blind spot lasts {gap:.2f} s'
    assert scenario.counter.switches == 0, scenario.counter.events
    assert len({track for _, _, track in walker}) == 1
    final = {t.id: t for t in scenario.tracker.tracks(confirmed_only=True)}
    track = final[walker[-1][2]]
    assert track.last_camera == 'back'
    assert len(final) == 2


def test_person_walking_through_the_blind_spot_without_embeddings_keeps_the_id():
    scenario = front_to_back(0, use_appearance=False)
    assert scenario.counter.switches == 0, scenario.counter.events


def test_negative_control_a_short_max_age_loses_the_person_in_the_blind_spot():
    scenario = front_to_back(0, config=TrackerConfig(max_age=1.0))
    assert scenario.counter.switches >= 1


def test_robot_turning_on_the_spot_keeps_tracks_of_standing_people():
    """The robot turns on the spot at 1 rad/s for 12 s with a front and a back camera (70 deg
    each); five people stand around it between 1.5 and 6 m. Detections are made in the rotating
    cameras and expressed in the map frame, with depth noise along the moving viewing ray and a
    0.01 rad tf/timing jitter of the heading. Every person leaves the views for about 2 s per
    half turn.

    (Motion only, without embeddings, this scene is not kept clean: the velocity of a standing
    person estimated from 1.2 s of noisy views, extrapolated over the 2 s gap, can put the
    prediction more than max_euclidean_distance away, and the person gets a new id.)"""
    rng = np.random.default_rng(7)
    standing = {i: np.array([r * math.cos(a), r * math.sin(a), 1.0]) for i, (r, a) in
                enumerate([(1.5, 0.3), (2.5, 1.6), (3.5, 2.9), (4.5, -2.0), (6.0, -0.7)])}
    bases = appearance_bank(rng, len(standing))
    scenario = Scenario(seed=11, use_appearance=True)
    omega = 1.0
    for k in range(int(12.0 * RATE)):
        for name, offset, phase in (('front', 0.0, 0.0), ('back', math.pi, 0.013)):
            t = k / RATE + phase
            heading = omega * t + offset
            camera = Camera(name, [0.15 * math.cos(heading), 0.15 * math.sin(heading), 1.2], heading)
            scenario.frame(t, camera, standing, bases, yaw_jitter=0.01)
        scenario.run_until(k / RATE + 0.03)
    scenario.finish()
    assert scenario.counter.switches == 0, scenario.counter.events
    # every person is held, out of view ones coasting (published COASTING, not CONFIRMED)
    tracks = scenario.tracker.tracks()
    assert all(t.status in (TrackStatus.CONFIRMED, TrackStatus.COASTING) for t in tracks)
    assert len(tracks) == len(standing), [(t.id, t.position) for t in tracks]
    assert scenario.tracker.stats.tracks_created == len(standing)
    for track in tracks:
        last = track.history[-1]  # filtered position at the last update
        distance = min(np.linalg.norm(last - p) for p in standing.values())
        assert distance < 0.25, (track.id, last)
        assert np.linalg.norm(track.velocity[:2]) < 0.75, 'a standing person is not walking'


def overlapping_cameras(duplicate_time_window=0.05, seed=0):
    """Two cameras on the robot look 20 deg left and right with 70 deg fields of view, so they
    overlap by 30 deg in front, where three people (1.5 m apart) walk slowly. The right camera's
    first view of each person is 0.6 m too deep (partly occluded at the image edge), 11 ms after
    the left camera started a track for that person: far outside that fresh track's gates."""
    left = Camera('left', [0.0, 0.1, 1.2], math.radians(20.0))
    right = Camera('right', [0.0, -0.1, 1.2], math.radians(-20.0), phase=0.011, first_view_error=0.6)
    bases = appearance_bank(np.random.default_rng(300 + seed), 3)
    scenario = Scenario(config=TrackerConfig(duplicate_time_window=duplicate_time_window), seed=seed)
    for k in range(int(6.0 * RATE)):
        for camera in (left, right):
            t = k / RATE + camera.phase
            people = {0: np.array([2.0, -0.4 + 0.12 * t, 1.0]), 1: np.array([3.5, 0.6 - 0.15 * t, 1.0]),
                      2: np.array([5.0, -0.5 + 0.15 * t, 1.0])}
            scenario.frame(t, camera, people, bases)
        scenario.run_until(k / RATE + 0.03)
    scenario.finish()
    return scenario


@pytest.mark.parametrize('seed', [0, 1])
def test_two_cameras_seeing_the_same_people_make_one_track_each(seed):
    scenario = overlapping_cameras(seed=seed)
    seen_by = {}
    for (camera, _, _), person in scenario.truth.items():
        seen_by.setdefault(person, set()).add(camera)
    assert all(cameras == {'left', 'right'} for cameras in seen_by.values()), seen_by
    assert scenario.counter.switches == 0, scenario.counter.events
    assert len(scenario.tracker.tracks(confirmed_only=True)) == 3
    assert scenario.tracker.stats.tracks_created == 3
    # The near person's bad first view (depth std 0.06 m at 2 m) was suppressed by the rule; the
    # far ones' fell inside their tracks' gates (depth std 0.14 and 0.27 m) and were matched.
    assert scenario.tracker.stats.detections_duplicate >= 1


def test_negative_control_without_the_duplicate_rule_the_second_view_starts_tracks():
    scenario = overlapping_cameras(duplicate_time_window=0.0)
    assert scenario.tracker.stats.tracks_created > 3
    assert scenario.counter.switches > 0
