# Python package layout for catkin (do not run directly; catkin_python_setup() uses it).
from setuptools import setup
from catkin_pkg.python_setup import generate_distutils_setup

setup(**generate_distutils_setup(
    packages=['map_tracking', 'map_tracking.gate', 'map_tracking.sim', 'map_tracking.tracking',
              'map_tracking.detection', 'map_tracking.detection.models', 'map_tracking.evaluation',
              'map_tracking.navigation', 'map_tracking.reid', 'map_tracking.runtime', 'map_tracking.training',
              'map_tracking.benchmark', 'map_tracking.geometry'],
    package_dir={'': 'src'},
))
