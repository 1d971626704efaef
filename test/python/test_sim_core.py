"""pytest: the ROS-free RGB-D simulator core (map_tracking.sim.{world,render,simulator})."""
import math
import os

import numpy as np
import pytest
import yaml

from map_tracking.sim.render import (BODY_RADIUS, TORSO_RADIUS, CameraConfig, Renderer, camera_pose,
                                     optical_frame, pitch_rotation)
from map_tracking.sim.simulator import ConfigError, SimConfig, Simulator
from map_tracking.sim.world import (Appearance, PeopleConfig, PersonState, WorldConfig, default_data_dir,
                                    load_obsmat)

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
WORLD = WorldConfig(length=14.0, width=5.0, wall_height=2.8)
APPEAR = [Appearance(height=1.8, shirt=(200, 30, 30), trousers=(30, 30, 90), skin=(200, 160, 130), stripes=0,
                     stripe_color=(255, 255, 255)),
          Appearance(height=1.7, shirt=(30, 200, 30), trousers=(60, 60, 60), skin=(200, 160, 130), stripes=3,
                     stripe_color=(255, 255, 255))]


def exact_camera(**kw):
    """A noise-free, hole-free front camera at base_link x = 0.2, z = 0.82."""
    args = dict(name='front', x=0.2, z=0.82, width=320, height=240, depth_noise_a=0.0, depth_noise_b=0.0,
                hole_probability=0.0, edge_hole_probability=0.0, max_range=10.0)
    args.update(kw)
    return CameraConfig(**args)


def person(pid, x, y, height=1.8):
    return PersonState(id=pid, position=(x, y, height / 2), velocity=(0.0, 0.0), yaw=0.0, height=height,
                       radius=0.25)


def render(cam, people, base=(0.0, 0.0, 0.0), seed=0):
    r = Renderer(cam, WORLD, APPEAR)
    return r.render(base, [(p, i) for i, p in enumerate(people)], np.random.default_rng(seed))


def model_config(count=4, seed=3, **people):
    cfg = SimConfig(seed=seed)
    cfg.people = PeopleConfig(count=count, source='model', **people)
    for c in cfg.cameras:
        c.width, c.height = 160, 120
    return cfg


# ------------------------------------------------------------------------------------------------
def test_same_seed_same_world_and_images_other_seed_differs():
    a, b, c = Simulator(model_config(seed=5)), Simulator(model_config(seed=5)), Simulator(model_config(seed=6))
    for t in (0.0, 1.3, 4.0):
        sa, sb, sc = a.step(t), b.step(t), c.step(t)
        assert [p.position for p in sa.people] == [p.position for p in sb.people]
        assert sa.map_to_odom == sb.map_to_odom and sa.odom_pose == sb.odom_pose
        for cam in a.camera_names:
            fa, fb = a.render(cam, t), b.render(cam, t)
            assert np.array_equal(fa.color, fb.color) and np.array_equal(fa.depth, fb.depth)
            assert fa.objects == fb.objects
    assert [p.position for p in sa.people] != [p.position for p in sc.people]
    # querying out of order re-simulates to the same state
    fresh = Simulator(model_config(seed=5)).step(1.3)
    assert [p.position for p in a.step(1.3).people] == [p.position for p in fresh.people]


def test_known_point_projects_to_known_pixel():
    cam = exact_camera()
    fx, fy, cx, cy = cam.intrinsics()
    assert abs(fx - 320 / (2 * math.tan(math.radians(65.0) / 2))) < 1e-9 and cx == 159.5 and cy == 119.5
    # person at map (3.2, 1.0): camera centre at (0.2, 0, 0.82) looking along +x, so in the optical frame
    # x = -1.0 (left), y = 0.82 - 0.9 (centre above the camera), z = 3.0
    f = render(cam, [person(1, 3.2, 1.0)])
    (ob,) = f.objects
    assert np.allclose(ob.position, (-1.0, 0.82 - 0.9, 3.0), atol=1e-9)
    u, v = fx * -1.0 / 3.0 + cx, fy * (0.82 - 0.9) / 3.0 + cy
    assert f.labels[int(round(v)), int(round(u))] == 1
    assert abs((ob.x1 + ob.x2) / 2 - u) < 1.0
    # box of the enclosing cylinder: top at the head, bottom at the feet (nearest ring point at z = 2.75)
    assert abs(ob.y1 - (fy * (0.82 - 1.8) / (3.0 - BODY_RADIUS) + cy)) < 0.5
    assert abs(ob.y2 - min(240.0, fy * 0.82 / (3.0 - BODY_RADIUS) + cy)) < 0.5
    # the optical frame convention: z forward along the camera's yaw, x right, y down
    T = camera_pose(cam, (0.0, 0.0, 0.0))
    assert np.allclose(T[:3, 2], [1, 0, 0]) and np.allclose(T[:3, 0], [0, -1, 0]) and np.allclose(T[:3, 1], [0, 0, -1])
    assert optical_frame('front') == 'front_color_optical_frame'


def test_depth_is_uint16_millimetres_of_the_z_coordinate():
    cam = exact_camera()
    f = render(cam, [person(1, 3.2, 0.0)])
    assert f.depth.dtype == np.uint16 and f.depth.shape == (240, 320) and f.color.dtype == np.uint8
    assert f.color.shape == (240, 320, 3)
    # torso front at x = 3.2 - 0.2 (radius): 2.8 m from the camera along z
    row = int(round(119.5 + cam.intrinsics()[1] * (0.82 - 1.2) / 2.8))
    assert f.depth[row, 160] == pytest.approx(2800, abs=2)
    # end wall at x = 7: z = 6.8 m (not the ray length) wherever the end wall is seen, e.g. at camera height
    assert f.depth[119, 100] == pytest.approx(6800, abs=1)
    assert f.depth[120, 220] == pytest.approx(6800, abs=1)
    # the side wall (y = 2.5) at the image's left edge, at z = 2.5 / tan(angle of that column)
    fx, _, cx, _ = cam.intrinsics()
    assert f.depth[119, 0] == pytest.approx(1000 * 2.5 * fx / (cx - 0.0), abs=2)


def test_occlusion_front_person_hides_the_one_behind():
    cam = exact_camera()
    alone = render(cam, [person(1, 2.5, 0.0), person(2, 4.5, 0.1)])
    vis = {o.id: o.visible_fraction for o in alone.objects}
    far_alone = {o.id: o.visible_fraction for o in render(cam, [person(2, 4.5, 0.1)]).objects}
    assert vis[1] > 0.95 and far_alone[2] > 0.95
    assert vis[2] < vis[1] and vis[2] < 0.6
    # at the front person's pixels, the depth is the front person's (2.3 m minus at most its radius)
    px = alone.labels == 1
    d = alone.depth[px].astype(float) / 1000.0
    d = d[d > 0]
    assert len(d) > 100 and np.all(d >= 2.3 - TORSO_RADIUS - 0.01) and np.all(d <= 2.3 + 0.01)
    # the one behind is drawn where it is not hidden
    assert np.any(alone.labels == 2)
    assert np.all(alone.depth[alone.labels == 2] >= 4.3 - TORSO_RADIUS * 1000)


def test_partly_outside_the_image_and_behind_the_camera():
    cam = exact_camera()
    # at the edge of the 65 degree view: about half inside
    y_edge = 3.0 * math.tan(math.radians(32.5))
    f = render(cam, [person(1, 3.2, y_edge), person(2, -3.0, 0.0)])
    ids = {o.id: o for o in f.objects}
    assert 2 not in ids                      # behind the camera: not listed
    assert 0.2 < ids[1].visible_fraction < 0.8
    assert ids[1].x1 == 0.0


def test_depth_noise_grows_with_distance():
    cam = exact_camera(depth_noise_a=0.001, depth_noise_b=0.0025)
    stds = []
    for bx in (5.0, 2.0):       # the end wall at z = 7 - bx - 0.2 = 1.8 and 4.8 m
        f = render(cam, [], base=(bx, 0.0, 0.0))
        z = 7.0 - bx - 0.2
        patch = f.depth[100:140, 130:190].astype(float) / 1000.0
        stds.append((z, np.std(patch - z)))
    for z, s in stds:
        assert s == pytest.approx(0.001 + 0.0025 * z * z, rel=0.15)
    assert stds[1][1] > 3 * stds[0][1]


def test_holes_and_range_limits():
    f = render(exact_camera(hole_probability=0.2), [], base=(3.0, 0.0, 0.0))
    patch = f.depth[60:180, 60:260]
    assert np.mean(patch == 0) == pytest.approx(0.2, abs=0.02)
    assert np.all(render(exact_camera(), [], base=(3.0, 0.0, 0.0)).depth[60:180, 60:260] > 0)
    # the end wall at 6.8 m: beyond a 6 m max range it reads 0, within 8 m it does not
    assert np.all(render(exact_camera(max_range=6.0), []).depth[110:130, 150:170] == 0)
    assert np.all(render(exact_camera(max_range=8.0), []).depth[110:130, 150:170] > 0)
    # nearer than min_range reads 0
    near = render(exact_camera(min_range=1.0), [person(1, 1.2, 0.0)])      # torso front at 0.8 m
    assert np.all(near.labels[60:90, 150:170] == 1) and np.all(near.depth[60:90, 150:170] == 0)
    near = render(exact_camera(min_range=0.5), [person(1, 1.2, 0.0)])
    assert np.all(near.depth[60:90, 150:170] > 0)
    # edge holes appear along the person's silhouette only
    e = render(exact_camera(edge_hole_probability=1.0), [person(1, 3.2, 0.0)])
    holes = e.depth == 0
    assert holes.any() and not holes[:, :100].any()


def test_people_beyond_max_range_are_not_listed():
    f = render(exact_camera(max_range=4.0), [person(1, 3.0, 0.0), person(2, 5.5, 1.0)])
    assert [o.id for o in f.objects] == [1]


def test_render_scale_keeps_full_resolution_outputs():
    full = render(exact_camera(), [person(1, 3.2, 0.3)])
    half = render(exact_camera(render_scale=0.5), [person(1, 3.2, 0.3)])
    assert half.color.shape == full.color.shape and half.depth.shape == full.depth.shape
    rel = np.abs(half.depth.astype(float) - full.depth.astype(float)) / np.maximum(full.depth, 1)
    assert np.median(rel) < 0.01 and np.mean(rel < 0.05) > 0.9
    assert half.objects[0].visible_fraction == pytest.approx(full.objects[0].visible_fraction, abs=0.05)
    assert np.allclose(half.K, full.K)


def test_model_people_stay_in_the_world_and_avoid_each_other():
    cfg = model_config(count=6, seed=11)
    sim = Simulator(cfg)
    assert sim.people_source == 'model'
    r, rr = cfg.people.radius, cfg.robot.radius
    heights, travelled, last = set(), np.zeros(6), None
    for k in range(0, 600):
        st = sim.step(k * 0.1)
        p = np.array([q.position[:2] for q in st.people])
        assert np.all(np.abs(p[:, 0]) <= WORLD.length / 2 - r + 1e-9)
        assert np.all(np.abs(p[:, 1]) <= WORLD.width / 2 - r + 1e-9)
        d = np.hypot(*(p[:, None, :] - p[None, :, :]).transpose(2, 0, 1))
        assert np.min(d + 10 * np.eye(6)) >= 2 * r - 0.02
        assert np.min(np.hypot(p[:, 0] - st.robot_pose[0], p[:, 1] - st.robot_pose[1])) >= r + rr - 0.02
        if last is not None:
            travelled += np.hypot(*(p - last).T)
        last = p
        heights |= {q.height for q in st.people}
    assert np.all(travelled > 20.0)          # they walk (about 1.2 m/s for 60 s)
    assert len(heights) == 6 and all(1.55 <= h <= 1.95 for h in heights)
    shirts = {a.shirt for a in sim.appearances}
    assert len(shirts) == 6


def test_trajectories_from_the_data_folder():
    data = default_data_dir()
    sets = ('eth/seq_eth', 'ucy/zara01', 'ucy/zara02')
    if not all(os.path.isfile(os.path.join(data, s, 'obsmat.txt')) for s in sets):
        pytest.skip(f'trajectory train sets not found under {data} (set MAP_TRACKING_DATA)')
    tracks = load_obsmat(os.path.join(data, 'eth/seq_eth/obsmat.txt'))
    t0 = next(iter(tracks.values()))
    assert np.allclose(np.diff(t0[:, 0]), 0.4, atol=1e-6)       # 2.5 Hz
    cfg = SimConfig(seed=2)
    cfg.people = PeopleConfig(count=5, source='data')
    sim = Simulator(cfg)
    assert sim.people_source == 'data'
    r = cfg.people.radius
    moved = np.zeros(5)
    last = None
    for k in range(300):
        st = sim.step(k * 0.2)
        p = np.array([q.position[:2] for q in st.people])
        assert np.all(np.abs(p[:, 0]) <= WORLD.length / 2 - r) and np.all(np.abs(p[:, 1]) <= WORLD.width / 2 - r)
        v = np.array([q.velocity for q in st.people])
        assert np.all(np.hypot(v[:, 0], v[:, 1]) < 4.0)
        if last is not None:
            moved += np.hypot(*(p - last).T)
        last = p
    assert np.all(moved > 5.0)
    # auto picks the data too
    assert Simulator(SimConfig(seed=2)).people_source == 'data'


def test_data_source_required_but_absent_is_a_clear_error(tmp_path):
    cfg = SimConfig()
    cfg.people = PeopleConfig(source='data', data_dir=str(tmp_path))
    with pytest.raises(ConfigError, match='people/source'):
        Simulator(cfg)
    cfg.people.source = 'auto'
    assert Simulator(cfg).people_source == 'model'


def test_localization_noise_and_drift_split_between_map_and_odom():
    cfg = model_config(count=0)
    cfg.robot.mode, cfg.robot.waypoints, cfg.robot.speed = 'waypoints', ((4.0, 0.0), (4.0, 1.5)), 0.5
    sim = Simulator(cfg)
    for t in (0.0, 3.0, 9.0, 20.0):
        st = sim.step(t)
        mx, my, myaw = st.map_to_odom
        ox, oy, oyaw = st.odom_pose
        # published map -> base_link = map_to_odom * odom_pose, within the localization noise of the truth
        c, s = math.cos(myaw), math.sin(myaw)
        est = (mx + c * ox - s * oy, my + s * ox + c * oy, myaw + oyaw)
        true = st.robot_pose
        assert math.hypot(est[0] - true[0], est[1] - true[1]) < 5 * cfg.localization.noise_xy * 1.5
        # odometry drifts with time: drift_xy * t, plus drift_yaw * t rotating the position about the origin
        err = math.hypot(ox - true[0], oy - true[1])
        spread = cfg.localization.drift_yaw * t * math.hypot(true[0], true[1]) + 1e-9
        assert cfg.localization.drift_xy * t - spread <= err <= cfg.localization.drift_xy * t + spread
        assert np.allclose(st.camera_poses['front'], camera_pose(cfg.cameras[0], true))
    assert sim.step(4.0).robot_pose[:2] == pytest.approx((2.0, 0.0))
    assert sim.step(8.0 + 1.0).robot_pose[:2] == pytest.approx((4.0, 0.5))
    exact = model_config(count=0)
    exact.localization.drift_xy = exact.localization.drift_yaw = 0.0
    exact.localization.noise_xy = exact.localization.noise_yaw = 0.0
    st = Simulator(exact).step(5.0)
    assert st.map_to_odom == pytest.approx((0.0, 0.0, 0.0)) and st.odom_pose == pytest.approx(st.robot_pose)


def test_config_file_parses_and_bad_values_name_the_key():
    with open(os.path.join(REPO, 'config', 'rgbd_simulator.yaml')) as f:
        params = yaml.safe_load(f)
    node_keys = ('use_sim_time', 'rate_factor', 'tf_rate', 'clock_rate', 'clock_start', 'duration',
                 'visibility_threshold')
    cfg = SimConfig.from_dict({k: v for k, v in params.items() if k not in node_keys})
    assert [c.name for c in cfg.cameras] == ['front', 'back'] and cfg.cameras[0].z == 0.82
    assert cfg.cameras[1].yaw == pytest.approx(math.pi) and cfg.cameras[0].rate == 15.0
    with pytest.raises(ConfigError, match='world/lenght'):
        SimConfig.from_dict({'world': {'lenght': 3}})
    with pytest.raises(ConfigError, match='robot/mode'):
        SimConfig.from_dict({'robot': {'mode': 'fly'}})
    with pytest.raises(ConfigError, match=r'cameras\[0\]/width'):
        SimConfig.from_dict({'cameras': [{'name': 'a', 'width': 'wide'}]})
    with pytest.raises(ConfigError, match='unknown simulator keys'):
        SimConfig.from_dict({'sed': 1})
    with pytest.raises(ConfigError, match='outside the hallway'):
        SimConfig.from_dict({'robot': {'mode': 'waypoints', 'waypoints': [[20, 0]]}})


def test_camera_overlay_keeps_the_default_mounts_of_front_and_back():
    cfg = SimConfig.from_dict({'cameras': [{'name': 'front', 'render_scale': 0.5}, {'name': 'back'},
                                           {'name': 'side', 'yaw': 1.5}]})
    front, back, side = cfg.cameras
    assert (front.x, front.yaw, front.z, front.render_scale) == (0.2, 0.0, 0.82, 0.5)
    assert back.x == -0.2 and back.yaw == pytest.approx(math.pi)
    assert (side.x, side.yaw) == (0.0, 1.5)


def test_pitched_camera_high_up_sees_the_known_point_at_its_pixel_with_its_depth():
    # 3 m up, pitched 30 deg down; a person 4 m ahead: in the pitched optical frame the body centre (map
    # (4.2, 0, 0.9)) is at y_level = 3 - 0.9 = 2.1 below, z_level = 4 ahead -> rotate by the pitch
    pitch = math.radians(30.0)
    cam = exact_camera(z=3.0, pitch=pitch, max_range=12.0)
    f = render(cam, [person(1, 4.2, 0.0)])
    (ob,) = f.objects
    c, s = math.cos(pitch), math.sin(pitch)
    y_p, z_p = c * 2.1 - s * 4.0, s * 2.1 + c * 4.0
    assert np.allclose(ob.position, (0.0, y_p, z_p), atol=1e-9)
    fx, fy, cx, cy = cam.intrinsics()
    u, v = cx, fy * y_p / z_p + cy
    assert f.labels[int(round(v)), int(round(u))] == 1
    # depth there: the torso's front, 0.2 m (its radius) nearer than the axis horizontally, so the point is
    # (4 - 0.2) / 4 of the way to the centre; depth is its pitched z
    d = f.depth[int(round(v)), int(round(u))] / 1000.0
    assert d == pytest.approx(z_p * (4.0 - TORSO_RADIUS) / 4.0, abs=0.01)
    # a floor pixel: its ray, turned into the level frame, meets the floor (3 m below) at pitched depth t
    uf, vf = 20, 230
    x_v, y_v, _ = pitch_rotation(pitch) @ np.array([(uf - cx) / fx, (vf - cy) / fy, 1.0])
    assert f.depth[vf, uf] / 1000.0 == pytest.approx(3.0 / y_v, abs=0.01)
    ys, xs = np.nonzero(f.labels == 1)
    # the ground-truth box (pitched projection of the enclosing cylinder) holds the person's pixels
    assert ob.x1 - 1 <= xs.min() and xs.max() <= ob.x2 + 1 and ob.y1 - 1 <= ys.min() and ys.max() <= ob.y2 + 1
    assert ob.visible_fraction > 0.8
    # tf convention: the optical axis points 30 deg below the horizon
    T = camera_pose(cam, (0.0, 0.0, 0.0))
    assert np.allclose(T[:3, 2], [c, 0.0, -s]) and np.allclose(T[:3, 0], [0, -1, 0])


def test_pitched_camera_sees_people_smaller_and_farther_and_pitch_has_a_limit():
    level = render(exact_camera(), [person(1, 3.2, 0.0)])
    high = render(exact_camera(z=4.0, pitch=math.radians(35.0), max_range=15.0), [person(1, 8.2, 0.0)])
    (a,), (b,) = level.objects, high.objects
    assert (b.y2 - b.y1) < 0.6 * (a.y2 - a.y1)
    # the floor fills the pitched view's lower part: depth there is the distance to the floor, not a wall
    assert 0 < high.depth[230, 160] < 8000
    with pytest.raises(ValueError, match='pitch'):
        Renderer(exact_camera(pitch=math.radians(70.0)), WORLD, APPEAR)


def _empty_hallway(**world):
    cfg = model_config(count=0)
    for k, v in world.items():
        setattr(cfg.world, k, v)
    return Simulator(cfg).render('front', 1.0).color.astype(int)


def test_surface_colours_and_textures_come_from_the_world_config():
    default = _empty_hallway()
    assert np.array_equal(default, _empty_hallway(wall_color=(196.0, 190.0, 172.0)))   # the defaults are the yaml's
    img = _empty_hallway(wall_color=(255.0, 0.0, 0.0), floor_color=(0.0, 255.0, 0.0),
                         ceiling_color=(0.0, 0.0, 255.0))
    dominant = img.argmax(axis=2)
    mid = dominant.shape[1] // 2
    top, bottom = dominant[:5, mid - 10:mid + 10], dominant[-5:]
    assert (bottom == 1).all() and (top == 2).all()            # the floor below, the ceiling above (level camera)
    assert (dominant == 0).mean() > 0.2                        # the wall ahead: red
    assert (img.max(axis=2) - np.sort(img, axis=2)[..., 1] > 20).all()   # every pixel one surface's pure colour
    # The floor's shade in a row varies only with its tiles: flat without contrast, checkered with it.
    flat = _empty_hallway(tile_contrast=0.0)[-3:, :, 1]
    checker = _empty_hallway(tile_contrast=0.5, tile_size=0.3)[-3:, :, 1]
    assert np.ptp(flat, axis=1).max() <= 2 < np.ptp(checker, axis=1).min()
    with pytest.raises(ConfigError, match='wall_color'):
        SimConfig.from_dict({'world': {'wall_color': [300, 0, 0]}})
    with pytest.raises(ConfigError, match='tile_size'):
        SimConfig.from_dict({'world': {'tile_size': 0}})


def test_varied_surfaces_are_seeded_and_change_the_images_not_the_people():
    from map_tracking.sim.world import vary_surfaces
    from map_tracking.training.data import sim_samples
    a, b = (vary_surfaces(WORLD, np.random.default_rng(s)) for s in (1, 2))
    assert a == vary_surfaces(WORLD, np.random.default_rng(1)) and a != b
    assert (a.length, a.width, a.wall_height) == (WORLD.length, WORLD.width, WORLD.wall_height)
    plain, varied = sim_samples(4, 1000), sim_samples(4, 1000, surfaces=True)
    for p, v in zip(plain, varied):
        assert p.source == v.source and np.array_equal(p.boxes, v.boxes)
        assert not np.array_equal(p.load_rgb(), v.load_rgb())
    assert np.array_equal(plain[0].load_rgb(), sim_samples(1, 1000)[0].load_rgb())
