# Overlay of config/camera_gate.yaml for launch/robot.launch: the front and back RealSense cameras
# (topics as in camera_gate.yaml) feed the box detector from start-up, so no service call is needed.
detectors: [bbox_detector, pose_detector]
connections:
  - {camera: front, detector: bbox_detector}
  - {camera: back, detector: bbox_detector}
