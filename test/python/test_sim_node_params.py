"""pytest: the rgbd_simulator adapter's parameter parsing (no master needed; needs the built messages)."""
import os

import pytest
import yaml

simulator_node = pytest.importorskip('map_tracking.sim.simulator_node',
                                     reason='rospy or the generated map_tracking messages are not importable '
                                            '(source devel/setup.bash of a built workspace)')
from map_tracking.sim.simulator import ConfigError  # noqa: E402

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def test_shipped_yaml_gives_the_documented_defaults():
    with open(os.path.join(REPO, 'config', 'rgbd_simulator.yaml')) as f:
        opts, cfg = simulator_node.parse_params(yaml.safe_load(f))
    assert opts == simulator_node.NODE_KEYS
    # The yaml documents the built-in defaults (declared once, in the config dataclasses): every value equal.
    assert (opts, cfg) == simulator_node.parse_params({})
    assert [c.name for c in cfg.cameras] == ['front', 'back']
    assert (cfg.cameras[0].width, cfg.cameras[0].height, cfg.cameras[0].rate) == (640, 480, 15.0)
    assert cfg.people.count == 4 and cfg.robot.mode == 'parked'


@pytest.mark.parametrize('params, key', [
    ({'rate_factor': 0}, '~rate_factor'), ({'use_sim_time': 'yes'}, '~use_sim_time'), ({'tf_rate': 'fast'}, '~tf_rate'),
    ({'people': {'count': -1}}, 'people/count'), ({'cameras': [{'name': 'front'}, {'name': 'front'}]}, 'unique')])
def test_bad_values_name_the_key(params, key):
    with pytest.raises(ConfigError, match=key):
        simulator_node.parse_params(params)


def test_camera_link_tf_carries_the_renderers_pitch():
    import math
    import numpy as np
    from scipy.spatial.transform import Rotation
    from map_tracking.sim.render import R_LINK_OPTICAL, CameraConfig, camera_pose
    cam = CameraConfig(yaw=0.7, pitch=0.4, x=0.0, y=0.0)
    q = simulator_node._yaw_pitch_q(cam.yaw, cam.pitch)
    R_link = Rotation.from_quat([q.x, q.y, q.z, q.w]).as_matrix()
    # base_link -> link (published) then link -> optical (static): the pose the renderer draws with
    assert np.allclose(R_link @ R_LINK_OPTICAL, camera_pose(cam, (0.0, 0.0, 0.0))[:3, :3])
    assert R_link[2, 0] == pytest.approx(-math.sin(0.4))   # the link's forward axis points down
