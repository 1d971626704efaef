# Overlay of config/rgbd_simulator.yaml for launch/demo.launch (make demo): ray-cast at half resolution
# (images, K and boxes stay 640x480), so that both cameras at 15 Hz keep near real time on a small machine.
cameras:
  - name: front
    render_scale: 0.5
  - name: back
    x: -0.2
    yaw: 3.14159265358979
    render_scale: 0.5
