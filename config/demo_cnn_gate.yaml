# Overlay of config/camera_gate.yaml for launch/demo.launch (detector:=cnn, the default): the simulator's front
# and back cameras (the RealSense topic names of camera_gate.yaml) feed the CenterNet detector bbox_detector from
# start-up, both into its one batch.
detectors: [bbox_detector]
connections:
  - {camera: front, detector: bbox_detector}
  - {camera: back, detector: bbox_detector}
