"""map_tracking.geometry: the camera models (Tsai, OpenCV, homographies; image <-> ground, the homography fit)
and the one ground-plane lift that the detector node's monocular mode and the real-data benchmark both run."""
import json

import numpy as np
import pytest

from map_tracking.geometry import cameras, ground_plane
from map_tracking.geometry.cameras import (HomographyGround, OpenCvCamera, TsaiCamera, fit_homography,
                                           fit_homography_from_gt, foot_points, ground_positions, tsai_rotation)
from map_tracking.geometry.ground_plane import (GroundPlaneConfig, GroundPlaneError, intersect_ground, lift_boxes,
                                                lift_feet, plane_from_transform)


# --- camera models -----------------------------------------------------------------------------------
def _tsai(kappa1=5e-3):
    # A camera 10 m up, 15 m back, looking at the origin (PETS-like numbers, world in mm).
    C = np.array([0.0, -15000.0, 10000.0])
    z = -C / np.linalg.norm(C)
    x = np.cross(z, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    R = np.stack([x, np.cross(z, x), z])
    return TsaiCamera(focal=5.5, kappa1=kappa1, cx=384.0, cy=288.0, sx=1.09, dpx=0.0051, dpy=0.00465, R=R,
                      T=-R @ C, width=768, height=576)


def test_tsai_round_trips_ground_points_with_distortion():
    cam = _tsai()
    xy = np.array([[0.0, 0.0], [3.0, 2.0], [-4.0, -3.0], [5.0, 6.0]])
    uv = cam.ground_to_image(xy)
    assert np.isfinite(uv).all()
    assert ((uv > 0) & (uv < [768, 576])).all(), uv
    np.testing.assert_allclose(cam.image_to_ground(uv), xy, atol=1e-6)
    # distortion matters: without kappa1 the same pixels land elsewhere
    assert np.abs(_tsai(kappa1=0.0).image_to_ground(uv) - xy).max() > 0.05


def test_tsai_reads_the_pets_xml_layout(tmp_path):
    p = tmp_path / 'cam.xml'
    p.write_text('<Camera name="x"><Geometry width="768" height="576" ncx="795" nfx="752" dx="4.85e-03" '
                 'dy="4.65e-03" dpx="5.1273e-03" dpy="4.65e-03"/><Intrinsic focal="5.55" kappa1="5.1e-03" '
                 'cx="324.2" cy="282.6" sx="1.09"/><Extrinsic tx="828" ty="-3175" tz="35469" rx="2.04" '
                 'ry="-0.89" rz="-0.43"/></Camera>')
    cam = TsaiCamera.from_xml(p)
    # Willson's convention R = Rz Ry Rx
    rx = np.array([[1, 0, 0], [0, np.cos(2.04), -np.sin(2.04)], [0, np.sin(2.04), np.cos(2.04)]])
    ry = np.array([[np.cos(-0.89), 0, np.sin(-0.89)], [0, 1, 0], [-np.sin(-0.89), 0, np.cos(-0.89)]])
    rz = np.array([[np.cos(-0.43), -np.sin(-0.43), 0], [np.sin(-0.43), np.cos(-0.43), 0], [0, 0, 1]])
    np.testing.assert_allclose(cam.R, rz @ ry @ rx, atol=1e-12)
    np.testing.assert_allclose(tsai_rotation(2.04, -0.89, -0.43), cam.R)
    assert cam.focal == pytest.approx(5.55) and cam.width == 768
    np.testing.assert_allclose(cam.R @ cam.R.T, np.eye(3), atol=1e-12)
    (tmp_path / 'bad.xml').write_text('<Camera/>')
    with pytest.raises(ValueError, match='Geometry'):
        TsaiCamera.from_xml(tmp_path / 'bad.xml')


def test_homography_round_trip_and_save_load(tmp_path):
    H = np.array([[0.02, 0.001, -5.0], [0.0005, 0.05, -12.0], [1e-5, 4e-4, 1.0]])
    g = HomographyGround(H)
    uv = np.array([[100.0, 300.0], [400.0, 500.0], [650.0, 250.0]])
    np.testing.assert_allclose(g.ground_to_image(g.image_to_ground(uv)), uv, atol=1e-8)
    for name in ('h.yaml', 'h.json'):
        g.save(tmp_path / name)
        np.testing.assert_allclose(HomographyGround.load(tmp_path / name).H, H)


def test_fit_homography_recovers_a_known_h_from_noisy_points():
    H = np.array([[0.02, 0.001, -5.0], [0.0005, 0.05, -12.0], [1e-5, 4e-4, 1.0]])
    rng = np.random.default_rng(1)
    uv = rng.uniform([0, 100], [768, 576], (300, 2))
    xy = HomographyGround(H).image_to_ground(uv)
    noisy = xy + rng.normal(0, 0.02, xy.shape)
    noisy[:15] += rng.uniform(3, 6, (15, 2))           # gross outliers
    fit = fit_homography(uv, noisy, ransac_threshold=0.2)
    assert fit.inliers[15:].mean() > 0.95 and not fit.inliers[:15].any()
    test_uv = rng.uniform([0, 100], [768, 576], (50, 2))
    err = np.linalg.norm(fit.model.image_to_ground(test_uv) - HomographyGround(H).image_to_ground(test_uv), axis=1)
    assert err.max() < 0.05, err.max()
    plain = fit_homography(uv[15:], noisy[15:])          # plain least squares on clean points
    assert np.linalg.norm(plain.model.image_to_ground(test_uv) - HomographyGround(H).image_to_ground(test_uv),
                          axis=1).max() < 0.05
    with pytest.raises(ValueError, match='at least 4'):
        fit_homography(uv[:3], xy[:3])


def test_fit_homography_from_a_mot15_gt_file(tmp_path):
    H = np.array([[0.02, 0.0, -5.0], [0.0, 0.05, -12.0], [0.0, 4e-4, 1.0]])
    g = HomographyGround(H)
    lines = []
    rng = np.random.default_rng(2)
    for k in range(40):
        x, y, w, h = rng.uniform(50, 600), rng.uniform(50, 300), 30.0, 80.0
        wx, wy = g.image_to_ground([[x + w / 2, y + h]])[0]
        lines.append(f'{k + 1},1,{x},{y},{w},{h},1,{wx},{wy},0')
    (tmp_path / 'gt.txt').write_text('\n'.join(lines) + '\n')
    fit = fit_homography_from_gt(tmp_path / 'gt.txt')
    assert fit.rms < 1e-3
    from map_tracking.benchmark.cli import main
    assert main(['fit-homography', '--gt', str(tmp_path / 'gt.txt'), '--out', str(tmp_path / 'H.json')]) == 0
    np.testing.assert_allclose(json.loads((tmp_path / 'H.json').read_text())['H'], fit.H)


def test_ground_covariance_grows_with_distance():
    g = HomographyGround(np.array([[0.02, 0.0, -5.0], [0.0, 0.05, -12.0], [0.0, 4e-4, 1.0]]))
    near, far = np.array([[300.0, 550.0]]), np.array([[300.0, 150.0]])
    d_near = np.linalg.norm(g.image_to_ground(near))
    d_far = np.linalg.norm(g.image_to_ground(far))
    c_near, c_far = g.ground_covariance(near, 2.0)[0], g.ground_covariance(far, 2.0)[0]
    assert np.trace(c_far) > np.trace(c_near) and np.linalg.eigvalsh(c_near).min() > 0
    pos, cov, valid = ground_positions(g, [[290.0, 500.0, 20.0, 50.0]], sigma_px=2.0, sigma_z=0.1)
    assert valid.all() and pos[0, 2] == 0.0 and cov[0, 2, 2] == pytest.approx(0.01)
    assert d_far != d_near


def test_opencv_camera_round_trip_and_units():
    rvec = np.array([1.76, 0.47, -0.33])
    from map_tracking.geometry.cameras import _rodrigues
    R = _rodrigues(rvec)
    cam = OpenCvCamera(np.array([[1743.0, 0, 934.0], [0, 1735.0, 444.0], [0, 0, 1]]),
                       np.array([-0.2, 0.05, 0.001, 0.001, 0.0]), R, np.array([-525.0, 45.0, 986.0]), unit=0.01)
    xy = np.array([[2.0, 5.0], [0.0, 8.0]])
    uv = cam.ground_to_image(xy)
    np.testing.assert_allclose(cam.image_to_ground(uv), xy, atol=1e-6)
    cv2 = pytest.importorskip('cv2')
    ref, _ = cv2.projectPoints(np.c_[xy * 100, np.zeros(2)], rvec, cam.t, cam.K, cam.dist)
    np.testing.assert_allclose(uv, ref.reshape(-1, 2), atol=1e-6)


def test_opencv_camera_file_for_any_sequence(tmp_path):
    """--ground takes an OpenCV camera file (type: opencv; yaml or json): the same camera as built in code,
    with rvec or R; bad files are refused with the reason, and a homography file still loads as one."""
    from map_tracking.geometry.cameras import CalibrationError, _rodrigues, load_ground_model
    rvec = [1.76, 0.47, -0.33]
    K = [[1743.0, 0, 934.0], [0, 1735.0, 444.0], [0, 0, 1]]
    dist = [-0.2, 0.05, 0.001, 0.001, 0.0]
    ref = OpenCvCamera(np.array(K), np.array(dist), _rodrigues(rvec), np.array([-525.0, 45.0, 986.0]), unit=0.01)
    (tmp_path / 'cam.yaml').write_text(f'type: opencv\nK: {K}\ndist: {dist}\nrvec: {rvec}\n'
                                       'tvec: [-525.0, 45.0, 986.0]\nunit: 0.01\n')
    (tmp_path / 'cam.json').write_text(json.dumps({'type': 'opencv', 'K': K, 'dist': dist,
                                                   'R': _rodrigues(rvec).tolist(), 'tvec': [-525.0, 45.0, 986.0],
                                                   'unit': 0.01}))
    uv = np.array([[900.0, 700.0], [300.0, 600.0]])
    for name in ('cam.yaml', 'cam.json'):
        cam = load_ground_model(tmp_path / name)
        assert isinstance(cam, OpenCvCamera)
        np.testing.assert_allclose(cam.image_to_ground(uv), ref.image_to_ground(uv), atol=1e-9)
        assert cam.has_heights                                       # a 3D camera: implied heights work
    bad = {'no K': 'type: opencv\nrvec: [0, 0, 0]\ntvec: [0, 0, 1]\n',
           'not a rotation': 'type: opencv\nK: [[1, 0, 0], [0, 1, 0], [0, 0, 1]]\nR: [[2, 0, 0], [0, 1, 0], '
                             '[0, 0, 1]]\ntvec: [0, 0, 1]\n',
           'syntax': 'type: opencv\nK: [[1, 0\n'}
    for why, text in bad.items():
        (tmp_path / 'bad.yaml').write_text(text)
        with pytest.raises(CalibrationError):
            load_ground_model(tmp_path / 'bad.yaml')
    HomographyGround(np.eye(3)).save(tmp_path / 'H.yaml')
    assert isinstance(load_ground_model(tmp_path / 'H.yaml'), HomographyGround)


# --- monocular ground-plane lift -----------------------------------------------------------------------
def test_ground_plane_lift_hand_computed_case():
    # Camera 1.0 m above a level floor, optical axis horizontal (optical frame: x right, y down, z forward):
    # the floor is y = 1 in the camera frame, normal up = (0, -1, 0), n . X + d = 0 with d = 1.
    K = np.array([[500.0, 0, 320], [0, 500.0, 240], [0, 0, 1]])
    n, d = np.array([0.0, -1.0, 0.0]), 1.0
    # foot pixel (320, 340): ray (0, 0.2, 1) meets y = 1 at z = 5 m; body centre 0.9 m up: (0, 0.1, 5).
    box = [300.0, 140.0, 340.0, 340.0]
    cfg = GroundPlaneConfig(body_height=0.9, height_sigma=0.1, pixel_sigma=1.0, pixel_sigma_rel=0.0)
    pos, cov, valid = lift_boxes([box], K, n, d, cfg)
    assert valid[0]
    np.testing.assert_allclose(pos[0], [0.0, 0.1, 5.0], atol=1e-12)
    # dF/dv: F = (0, 1, 500 / (v - 240)), dz/dv = -500 / 100^2 = -0.05 m/px; dF/du: dx/du = s / f = 0.01.
    np.testing.assert_allclose(cov[0], np.diag([0.01 ** 2, 0.1 ** 2, 0.05 ** 2]), atol=1e-12)
    F, s, J = intersect_ground([[320.0, 340.0]], K, n, d)
    np.testing.assert_allclose(J[0], [[0.01, 0.0], [0.0, 0.0], [0.0, -0.05]], atol=1e-12)
    # a far person has a larger covariance; a foot above the horizon has no position
    pos2, cov2, valid2 = lift_boxes([[300.0, 200.0, 340.0, 260.0], [300.0, 100.0, 340.0, 200.0]], K, n, d, cfg)
    assert valid2.tolist() == [True, False] and np.isnan(pos2[1]).all()
    assert cov2[0, 2, 2] > cov[0, 2, 2]
    assert np.linalg.eigvalsh(cov[0]).min() > 0


def test_plane_from_transform_and_bad_input():
    # ground frame (z up) seen from a camera 1.2 m up looking along the ground x axis
    R = np.array([[0.0, -1.0, 0.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]])   # ground -> optical frame
    t = R @ np.array([0.0, 0.0, -1.2])
    n, d = plane_from_transform(R, t)
    np.testing.assert_allclose(n, [0, -1, 0], atol=1e-12)
    assert d == pytest.approx(1.2)
    with pytest.raises(GroundPlaneError, match='K'):
        lift_boxes([[0, 0, 1, 1]], np.zeros((3, 3)), n, d)
    with pytest.raises(GroundPlaneError, match='height_sigma'):
        lift_boxes([[0, 0, 1, 1]], np.eye(3), n, d, GroundPlaneConfig(height_sigma=0.0))


# --- the one lift -----------------------------------------------------------------------------------------
def test_lift_feet_puts_the_body_centre_along_up_with_pixel_and_height_noise():
    feet = np.array([[1.0, 2.0, 0.0], [0.0, 0.0, 0.0]])
    J = np.array([[[0.02, 0.0], [0.0, 0.05], [0.0, 0.0]], [[0.01, 0.01], [0.0, 0.02], [0.0, 0.0]]])
    up = np.array([0.0, 0.0, 1.0])
    pos, cov = lift_feet(feet, J, up, [100.0, 50.0], 2.0, 0.01, 0.9, 0.15)
    np.testing.assert_allclose(pos, feet + [0, 0, 0.9])
    sigma = np.array([2.0 + 1.0, 2.0 + 0.5])
    for k in range(2):
        np.testing.assert_allclose(cov[k], J[k] @ J[k].T * sigma[k] ** 2 + 0.15 ** 2 * np.outer(up, up))
        assert np.linalg.eigvalsh(cov[k]).min() > 0
    # without the height noise the covariance is the pixel noise's alone: rank 2, nothing along up
    _, flat = lift_feet(feet, J, up, [100.0, 50.0], 2.0, 0.01, 0.9, 0.0)
    assert np.allclose(flat[:, 2, :], 0.0)


def test_the_detector_and_the_benchmark_run_the_same_lift(monkeypatch):
    calls = []
    real = ground_plane.lift_feet

    def spy(*args, **kwargs):
        calls.append(args)
        return real(*args, **kwargs)
    monkeypatch.setattr(ground_plane, 'lift_feet', spy)
    monkeypatch.setattr(cameras, 'lift_feet', spy)
    K = np.array([[500.0, 0, 320], [0, 500.0, 240], [0, 0, 1]])
    lift_boxes([[300.0, 140.0, 340.0, 340.0]], K, np.array([0.0, -1.0, 0.0]), 1.0)
    ground_positions(HomographyGround(np.array([[0.02, 0.0, -6.0], [0.0, 0.05, -10.0], [0.0, 0.0, 1.0]])),
                     [[100.0, 200.0, 30.0, 80.0]])
    assert len(calls) == 2


def test_benchmark_positions_are_the_lift_of_the_models_ground_points():
    g = HomographyGround(np.array([[0.02, 0.001, -6.0], [0.0005, 0.05, -10.0], [0.0, 0.0002, 1.0]]))
    boxes = np.array([[100.0, 200.0, 30.0, 80.0], [400.0, 50.0, 20.0, 60.0]])
    pos, cov, valid = ground_positions(g, boxes, sigma_px=2.0, sigma_rel=0.03, z=0.0, sigma_z=0.1)
    assert valid.all()
    uv = foot_points(boxes)
    np.testing.assert_allclose(pos[:, :2], g.image_to_ground(uv))
    np.testing.assert_allclose(pos[:, 2], 0.0)
    np.testing.assert_allclose(cov[:, :2, :2], g.ground_covariance(uv, 2.0 + 0.03 * boxes[:, 3]))
    np.testing.assert_allclose(cov[:, 2, 2], 0.1 ** 2)
    np.testing.assert_allclose(cov[:, :2, 2], 0.0)
