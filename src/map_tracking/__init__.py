"""map_tracking: detection and tracking of people and objects in the map frame.

Each component is a ROS-free core (plain data in, plain results out) and a thin ROS adapter:
``map_tracking.gate.core`` / ``map_tracking.gate.node`` for the camera gate.
"""
