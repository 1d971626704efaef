<?xml version="1.0"?>
<package format="3">
  <name>map_tracking</name>
  <version>0.1.0</version>
  <description>
    Detection and tracking of people and objects around a mobile robot in the map frame:
    camera gate, CenterNet detectors with 3D lift, map-frame transformer and a global
    DeepSORT-style tracker (after Juel et al., ICINCO 2020).
  </description>
  <maintainer email="map-tracking@example.org">map_tracking developers</maintainer>
  <license>BSD-3-Clause</license>

  <buildtool_depend>catkin</buildtool_depend>
  <buildtool_depend condition="$ROS_PYTHON_VERSION == 3">python3-setuptools</buildtool_depend>

  <build_depend>eigen</build_depend>
  <build_depend>message_generation</build_depend>
  <build_depend>pybind11-dev</build_depend>
  <build_export_depend>message_runtime</build_export_depend>
  <exec_depend>message_runtime</exec_depend>

  <depend>diagnostic_msgs</depend>
  <depend>geometry_msgs</depend>
  <depend>message_filters</depend>
  <depend>nav_msgs</depend>
  <depend>roscpp</depend>
  <depend>rospy</depend>
  <depend>sensor_msgs</depend>
  <depend>std_msgs</depend>
  <depend>tf2</depend>
  <depend>tf2_geometry_msgs</depend>
  <depend>tf2_ros</depend>
  <depend>visualization_msgs</depend>

  <exec_depend condition="$ROS_PYTHON_VERSION == 3">python3-matplotlib</exec_depend>
  <exec_depend condition="$ROS_PYTHON_VERSION == 3">python3-numpy</exec_depend>
  <exec_depend condition="$ROS_PYTHON_VERSION == 3">python3-opencv</exec_depend>
  <exec_depend condition="$ROS_PYTHON_VERSION == 3">python3-scipy</exec_depend>
  <exec_depend condition="$ROS_PYTHON_VERSION == 3">python3-torch</exec_depend>
  <exec_depend condition="$ROS_PYTHON_VERSION == 3">python3-torchvision</exec_depend>
  <exec_depend>rosgraph</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>rosservice</exec_depend>

  <test_depend>rosgraph</test_depend>
  <test_depend>rostest</test_depend>
  <test_depend>rosunit</test_depend>
  <test_depend>gtest</test_depend>
  <test_depend condition="$ROS_PYTHON_VERSION == 3">python3-pytest</test_depend>
  <test_depend condition="$ROS_PYTHON_VERSION == 3">python3-scipy</test_depend>
  <test_depend condition="$ROS_PYTHON_VERSION == 3">python3-yaml</test_depend>
</package>
