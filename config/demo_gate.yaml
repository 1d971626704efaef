# Overlay of config/camera_gate.yaml for the foundation demo (launch/gate_demo.launch): two synthetic
# cameras, the back one sending a bad frame now and then, and three connections open at start.
connections:
  - {camera: front, detector: bbox_detector}
  - {camera: back, detector: bbox_detector}
  - {camera: front, detector: pose_detector}
