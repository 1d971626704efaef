"""rospy adapter of the RGB-D simulator (core: map_tracking.sim.simulator; entry point: rgbd_simulator).

Publishes, relative to the node's namespace, for each camera <c> (all five with one stamp per frame,
images and infos with frame_id <c>_color_optical_frame):
    <c>/color/image_raw                      sensor_msgs/Image rgb8
    <c>/aligned_depth_to_color/image_raw     sensor_msgs/Image 16UC1 (mm, 0 = no reading)
    <c>/color/camera_info                    sensor_msgs/CameraInfo
    <c>/aligned_depth_to_color/camera_info   sensor_msgs/CameraInfo (same as colour: depth is registered)
    <c>/ground_truth_view                    map_tracking/GroundTruthView
and
    ground_truth    map_tracking/Tracks in map: every person, visible or not, at every frame time;
                    state CONFIRMED, hits 0, age = sim time, last_camera = the cameras whose latest frame
                    sees the person with visible_fraction > ~visibility_threshold, joined by ',' ('' = none)
    tf              map -> odom -> base_link (dynamic, at every frame time and ~tf_rate),
                    base_link -> <c>_link -> <c>_color_optical_frame (static)
    /clock          when ~use_sim_time is true: the node drives time (see config/rgbd_simulator.yaml)
"""
import math
import time

import rospy
import tf2_ros
from geometry_msgs.msg import Quaternion, TransformStamped
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import CameraInfo, Image
from std_msgs.msg import Header

from map_tracking.msg import GroundTruthObject, GroundTruthView, Track, Tracks
from map_tracking.sim.render import Q_LINK_OPTICAL, optical_frame
from map_tracking.sim.simulator import ConfigError, SimConfig, Simulator

# Node-only keys of the private namespace; everything else is the simulator's SimConfig.
NODE_KEYS = {'use_sim_time': False, 'rate_factor': 1.0, 'tf_rate': 30.0, 'clock_rate': 100.0,
             'clock_start': 1.0, 'duration': 0.0, 'visibility_threshold': 0.1}


def _yaw_q(yaw):
    return Quaternion(0.0, 0.0, math.sin(yaw / 2.0), math.cos(yaw / 2.0))


def _yaw_pitch_q(yaw, pitch):
    """Rz(yaw) Ry(pitch): pitch > 0 tilts the link's x axis (forward) down."""
    cy, sy, cp, sp = math.cos(yaw / 2.0), math.sin(yaw / 2.0), math.cos(pitch / 2.0), math.sin(pitch / 2.0)
    return Quaternion(-sy * sp, cy * sp, sy * cp, cy * cp)


def _tf(stamp, parent, child, x, y, z, q):
    t = TransformStamped()
    t.header.stamp, t.header.frame_id, t.child_frame_id = stamp, parent, child
    t.transform.translation.x, t.transform.translation.y, t.transform.translation.z = x, y, z
    t.transform.rotation = q
    return t


def parse_params(params):
    """(node options dict, SimConfig) from the node's private parameter dict; raises ConfigError."""
    params = dict(params or {})
    opts = {}
    for key, default in NODE_KEYS.items():
        value = params.pop(key, default)
        if isinstance(default, bool):
            if not isinstance(value, bool):
                raise ConfigError(f'~{key}: {value!r}; allowed: true or false')
        else:
            try:
                value = float(value)
            except (TypeError, ValueError):
                raise ConfigError(f'~{key}: {value!r} is not a number') from None
            if key in ('rate_factor', 'tf_rate', 'clock_rate') and value <= 0:
                raise ConfigError(f'~{key}: {value}; allowed: > 0')
            if key in ('duration', 'clock_start') and value < 0:
                raise ConfigError(f'~{key}: {value}; allowed: >= 0')
        opts[key] = value
    return opts, SimConfig.from_dict(params)


class SimulatorNode:
    def __init__(self, opts, config: SimConfig):
        self.o = opts
        self.sim = Simulator(config)
        self.names = self.sim.camera_names
        self._pubs = {}
        for c in self.names:
            self._pubs[c] = dict(
                color=rospy.Publisher(f'{c}/color/image_raw', Image, queue_size=2),
                depth=rospy.Publisher(f'{c}/aligned_depth_to_color/image_raw', Image, queue_size=2),
                color_info=rospy.Publisher(f'{c}/color/camera_info', CameraInfo, queue_size=2),
                depth_info=rospy.Publisher(f'{c}/aligned_depth_to_color/camera_info', CameraInfo, queue_size=2),
                view=rospy.Publisher(f'{c}/ground_truth_view', GroundTruthView, queue_size=2))
        self._gt_pub = rospy.Publisher('ground_truth', Tracks, queue_size=5)
        self._clock_pub = rospy.Publisher('/clock', Clock, queue_size=10) if opts['use_sim_time'] else None
        self._tf = tf2_ros.TransformBroadcaster()
        self._static = tf2_ros.StaticTransformBroadcaster()
        self._visible = {c: {} for c in self.names}     # camera -> {person id: visible fraction}
        self._wall_start = time.time()
        rospy.loginfo('rgbd_simulator: %d people from %s, cameras %s, %s', config.people.count,
                      self.sim.people_source, ','.join(self.names),
                      f"sim time (/clock from {opts['clock_start']} s, rate_factor {opts['rate_factor']})"
                      if opts['use_sim_time'] else 'wall time')

    def stamp(self, t):
        base = self.o['clock_start'] if self.o['use_sim_time'] else self._wall_start
        return rospy.Time.from_sec(base + t)

    def _static_tfs(self):
        stamp = self.stamp(0.0)
        out = []
        for cam in self.sim.config.cameras:
            out.append(_tf(stamp, 'base_link', f'{cam.name}_link', cam.x, cam.y, cam.z,
                           _yaw_pitch_q(cam.yaw, cam.pitch)))
            out.append(_tf(stamp, f'{cam.name}_link', optical_frame(cam.name), 0.0, 0.0, 0.0,
                           Quaternion(*Q_LINK_OPTICAL)))
        self._static.sendTransform(out)

    def _publish_tf(self, state, stamp):
        mx, my, myaw = state.map_to_odom
        ox, oy, oyaw = state.odom_pose
        self._tf.sendTransform([_tf(stamp, 'map', 'odom', mx, my, 0.0, _yaw_q(myaw)),
                                _tf(stamp, 'odom', 'base_link', ox, oy, 0.0, _yaw_q(oyaw))])

    @staticmethod
    def _image(header, array, encoding):
        return Image(header=header, height=array.shape[0], width=array.shape[1], encoding=encoding,
                     is_bigendian=0, step=array.strides[0], data=array.tobytes())

    def _publish_frame(self, camera, t, stamp):
        frame = self.sim.render(camera, t)
        header = Header(stamp=stamp, frame_id=frame.frame_id)
        K = frame.K
        info = CameraInfo(header=header, width=frame.color.shape[1], height=frame.color.shape[0],
                          distortion_model='plumb_bob', D=[0.0] * 5, K=[float(v) for v in K.ravel()],
                          R=[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
                          P=[K[0, 0], 0.0, K[0, 2], 0.0, 0.0, K[1, 1], K[1, 2], 0.0, 0.0, 0.0, 1.0, 0.0])
        view = GroundTruthView(header=header, camera=camera)
        for ob in frame.objects:
            m = GroundTruthObject(id=ob.id, label=ob.label, visible_fraction=ob.visible_fraction,
                                  x1=ob.x1, y1=ob.y1, x2=ob.x2, y2=ob.y2)
            m.position.x, m.position.y, m.position.z = ob.position
            view.objects.append(m)
        p = self._pubs[camera]
        p['color'].publish(self._image(header, frame.color, 'rgb8'))
        p['depth'].publish(self._image(header, frame.depth, '16UC1'))
        p['color_info'].publish(info)
        p['depth_info'].publish(info)
        p['view'].publish(view)
        self._visible[camera] = {ob.id: ob.visible_fraction for ob in frame.objects}

    def _publish_ground_truth(self, state, stamp):
        msg = Tracks(header=Header(stamp=stamp, frame_id='map'))
        thr = self.o['visibility_threshold']
        for person in state.people:
            tr = Track(id=person.id, label='person', state=Track.CONFIRMED, hits=0, age=state.t,
                       time_since_update=0.0, has_orientation=True, orientation=_yaw_q(person.yaw))
            tr.position.x, tr.position.y, tr.position.z = person.position
            tr.velocity.x, tr.velocity.y = person.velocity
            tr.last_camera = ','.join(c for c in self.names if self._visible[c].get(person.id, 0.0) > thr)
            msg.tracks.append(tr)
        self._gt_pub.publish(msg)

    def run(self):
        """The loop: events at camera frame times, ~tf_rate and (sim time) ~clock_rate, paced on the wall
        clock. Sim time never skips: when rendering is slower than ~rate_factor allows, sim time runs slower.
        Wall time: a camera that falls behind skips frames to stay current."""
        o = self.o
        sim_mode = o['use_sim_time']
        rates = {c.name: c.rate for c in self.sim.config.cameras}
        count = {c: 0 for c in self.names}           # next frame index per camera
        n_tf, n_clock = 0, 0
        skipped, frames = 0, 0
        if sim_mode:
            self._clock_pub.publish(Clock(clock=self.stamp(0.0)))
        self._static_tfs()
        wall0 = time.monotonic()
        last_report = wall0
        t = 0.0
        while not rospy.is_shutdown():
            events = {c: count[c] / rates[c] for c in self.names}
            t_tf = n_tf / o['tf_rate']
            t_clock = n_clock / o['clock_rate'] if sim_mode else math.inf
            t = min(min(events.values()), t_tf, t_clock)
            if o['duration'] > 0 and t > o['duration']:
                rospy.loginfo('rgbd_simulator: reached ~duration %.1f s of sim time', o['duration'])
                break
            if sim_mode:
                delay = wall0 + t / o['rate_factor'] - time.monotonic()
            else:
                delay = (self._wall_start + t) - time.time()
            if delay > 0:
                time.sleep(delay)
            elif not sim_mode:
                # wall time: a camera already late by a period skips to its latest due frame
                now = time.time() - self._wall_start
                for c in self.names:
                    if now - events[c] >= 1.0 / rates[c]:
                        latest = int(math.floor(now * rates[c]))
                        skipped += latest - count[c]
                        count[c] = latest
                        events[c] = latest / rates[c]
                if now - t_tf >= 1.0 / o['tf_rate']:
                    n_tf = int(math.floor(now * o['tf_rate']))
                    t_tf = n_tf / o['tf_rate']
                t = min(min(events.values()), t_tf)
            stamp = self.stamp(t)
            if sim_mode and t >= t_clock - 1e-12:
                self._clock_pub.publish(Clock(clock=stamp))
                n_clock += 1
            due = [c for c in self.names if events[c] <= t + 1e-9]
            state = None
            if due or t >= t_tf - 1e-12:
                state = self.sim.step(t)
                self._publish_tf(state, stamp)
                while n_tf / o['tf_rate'] <= t + 1e-9:
                    n_tf += 1
            for c in due:
                try:
                    self._publish_frame(c, t, stamp)
                    frames += 1
                except Exception as error:  # a broken frame must not stop the simulator
                    rospy.logerr_throttle(5.0, f'rgbd_simulator: camera {c} at t={t:.3f}: {error!r}')
                count[c] += 1
            if due:
                self._publish_ground_truth(state, stamp)
            now = time.monotonic()
            if now - last_report > 10.0:
                rospy.loginfo('rgbd_simulator: sim time %.1f s, %.2fx real time, %d frames, %d skipped', t,
                              t / max(now - wall0, 1e-9), frames, skipped)
                last_report = now


def main():
    rospy.init_node('rgbd_simulator')
    try:
        opts, config = parse_params(rospy.get_param('~', {}))
        if rospy.get_param('/use_sim_time', False) and not opts['use_sim_time']:
            raise ConfigError('/use_sim_time is true but ~use_sim_time is false: nobody would publish /clock; '
                              'set both (roslaunch map_tracking rgbd_simulator.launch use_sim_time:=true)')
        node = SimulatorNode(opts, config)
    except (ConfigError, ValueError) as error:
        rospy.logfatal('rgbd_simulator: %s', error)
        raise SystemExit(2)
    try:
        node.run()
    except rospy.ROSInterruptException:
        pass
