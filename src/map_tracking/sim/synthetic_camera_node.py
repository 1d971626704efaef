"""rospy adapter of the synthetic camera.

Publishes colour, registered depth and both camera infos with one stamp per frame, under the
RealSense driver's topic names relative to the node's namespace (color/image_raw,
aligned_depth_to_color/image_raw, color/camera_info, aligned_depth_to_color/camera_info).
"""
import rospy
from sensor_msgs.msg import CameraInfo, Image
from std_msgs.msg import Header

from map_tracking.sim.synthetic_camera import (COLOR_ENCODINGS, DEPTH_ENCODINGS, SyntheticCameraConfig,
                                               intrinsics, render)


class SyntheticCameraNode:
    """Parameters: ~camera (frame id prefix), ~rate (Hz), ~width, ~height, ~depth_encoding,
    ~color_encoding, ~bad_every (every Nth frame gets a depth image of the wrong size; 0 = never)."""

    def __init__(self):
        camera = rospy.get_param('~camera', rospy.get_namespace().strip('/') or 'camera')
        self._config = SyntheticCameraConfig(
            width=int(rospy.get_param('~width', 320)), height=int(rospy.get_param('~height', 240)),
            depth_encoding=rospy.get_param('~depth_encoding', '16UC1'),
            color_encoding=rospy.get_param('~color_encoding', 'rgb8'))
        if self._config.depth_encoding not in DEPTH_ENCODINGS or self._config.color_encoding not in COLOR_ENCODINGS:
            raise ValueError(f'~depth_encoding must be one of {DEPTH_ENCODINGS} and ~color_encoding one of '
                             f'{COLOR_ENCODINGS}, got {self._config.depth_encoding!r}, {self._config.color_encoding!r}')
        self._bad_every = int(rospy.get_param('~bad_every', 0))
        self._frame_id = f'{camera}_color_optical_frame'
        self._pubs = [rospy.Publisher(name, kind, queue_size=5) for name, kind in (
            ('color/image_raw', Image), ('aligned_depth_to_color/image_raw', Image),
            ('color/camera_info', CameraInfo), ('aligned_depth_to_color/camera_info', CameraInfo))]
        self._index = 0
        self._timer = rospy.Timer(rospy.Duration(1.0 / float(rospy.get_param('~rate', 15.0))), self._tick, reset=True)

    def _image(self, header, array, encoding):
        return Image(header=header, height=array.shape[0], width=array.shape[1], encoding=encoding,
                     is_bigendian=0, step=array.strides[0], data=array.tobytes())

    def _tick(self, _event):
        cfg = self._config
        header = Header(stamp=rospy.Time.now(), frame_id=self._frame_id)
        color, depth = render(cfg, self._index)
        self._index += 1
        if self._bad_every and self._index % self._bad_every == 0:
            depth = depth[: cfg.height // 2, : cfg.width // 2].copy()
        info = CameraInfo(header=header, width=cfg.width, height=cfg.height, distortion_model='plumb_bob',
                          D=[0.0] * 5, K=intrinsics(cfg))
        info.P = [info.K[0], 0.0, info.K[2], 0.0, 0.0, info.K[4], info.K[5], 0.0, 0.0, 0.0, 1.0, 0.0]
        info.R = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
        messages = (self._image(header, color, cfg.color_encoding), self._image(header, depth, cfg.depth_encoding),
                    info, info)
        for pub, msg in zip(self._pubs, messages):
            pub.publish(msg)


def main():
    rospy.init_node('synthetic_camera')
    try:
        SyntheticCameraNode()
    except ValueError as error:
        rospy.logfatal('synthetic_camera: %s', error)
        raise SystemExit(2)
    rospy.spin()
