# Overlay of config/camera_gate.yaml for launch/demo.launch: the simulator's front and back cameras (the
# RealSense topic names of camera_gate.yaml) feed the SIMULATED detector from start-up.
detectors: [sim_detector]
connections:
  - {camera: front, detector: sim_detector}
  - {camera: back, detector: sim_detector}
