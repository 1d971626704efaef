"""Offline real-data benchmark (ROS-free): camera models to the ground plane, the MOT runner, Wildtrack.

    rosrun map_tracking benchmark_mot --help
"""
