<?xml version="1.0"?>
<!-- The pipeline on a robot: camera_gate -> detector(s) -> map_transformer -> tracker.

     Cameras come from the robot's drivers (realsense2_camera with align_depth:=true under the
     namespaces named in the gate's ~cameras), tf from robot_state_publisher and the localiser.
     Example, one box detector fed by both cameras from start-up:
       roslaunch map_tracking robot.launch weights:=$HOME/weights/ctdet_coco_resdcn18.pth
     Open or close connections at run time:
       rosservice call /camera_gate/add_connection "{camera: back, detector: bbox_detector}"
     Topics (root namespace): /bbox_detector/rgbd, /bbox_detector/detections (camera frames),
     /detections (tracking frame), /tracks, /markers, /diagnostics. -->
<launch>
  <!-- Gate overlay yaml: the robot's cameras and the connections to open at start (see
       config/camera_gate.yaml). The default opens front and back -> bbox_detector. -->
  <arg name="gate_overlay" default="$(find map_tracking)/config/robot_gate.yaml"/>
  <!-- Box detector checkpoint (see config/detector.yaml ~weights; required). -->
  <arg name="weights" default=""/>
  <!-- Detector configuration: model resdcn18 | dla34 | mobilenetv2, task ctdet | multi_pose. -->
  <arg name="model" default="resdcn18"/>
  <arg name="task" default="ctdet"/>
  <!-- cpu, cuda or cuda:N. -->
  <arg name="device" default="cpu"/>
  <!-- Tracking frame: map (identities survive robot motion) or odom. -->
  <arg name="target_frame" default="map"/>

  <include file="$(find map_tracking)/launch/camera_gate.launch">
    <arg name="overlay" value="$(arg gate_overlay)"/>
  </include>

  <!-- The node name is the gate's detector name: it then reads /bbox_detector/rgbd as ~rgbd. -->
  <node pkg="map_tracking" type="detector" name="bbox_detector" output="screen">
    <rosparam command="load" file="$(find map_tracking)/config/detector.yaml"/>
    <param name="weights" value="$(arg weights)"/>
    <param name="model" value="$(arg model)"/>
    <param name="task" value="$(arg task)"/>
    <param name="device" value="$(arg device)"/>
  </node>

  <include file="$(find map_tracking)/launch/map_transformer.launch">
    <arg name="detections_in" value="bbox_detector/detections"/>
    <arg name="target_frame" value="$(arg target_frame)"/>
  </include>

  <include file="$(find map_tracking)/launch/tracker.launch">
    <arg name="target_frame" value="$(arg target_frame)"/>
  </include>
</launch>
