<?xml version="1.0"?>
<!-- The pipeline on a robot: camera_gate -> detector(s) -> map_transformer -> tracker.

     Cameras come from the robot's drivers (realsense2_camera with align_depth:=true under the
     namespaces named in the gate's ~cameras), tf from robot_state_publisher and the localiser.
     By default the detector is the package's own person CenterNet (mobilenetv2, models/, config/detector.yaml).
     An official checkpoint instead:
       roslaunch map_tracking robot.launch model:=resdcn18 weights:=$HOME/weights/ctdet_coco_resdcn18.pth labels:=[person]
     Open or close connections at run time:
       rosservice call /camera_gate/add_connection "{camera: back, detector: bbox_detector}"
     Topics (root namespace): /bbox_detector/rgbd, /bbox_detector/detections (camera frames),
     /detections (tracking frame), /tracks, /markers, /diagnostics. -->
<launch>
  <!-- Gate overlay yaml: the robot's cameras and the connections to open at start (see
       config/camera_gate.yaml). The default opens front and back -> bbox_detector. -->
  <arg name="gate_overlay" default="$(find map_tracking)/config/robot_gate.yaml"/>
  <!-- Box detector checkpoint (config/detector.yaml ~weights); "" keeps the yaml's: the shipped
       models/centernet_mobilenetv2_person.pth. -->
  <arg name="weights" default=""/>
  <!-- Detector configuration: model mobilenetv2 | resdcn18 | dla34, task ctdet | multi_pose; "" keeps the yaml's
       (mobilenetv2, ctdet). -->
  <arg name="model" default=""/>
  <arg name="task" default=""/>
  <!-- Class names to keep, a yaml list such as [person]; "" keeps the yaml's ([] = all). -->
  <arg name="labels" default=""/>
  <!-- cpu, cuda or cuda:N. -->
  <arg name="device" default="cpu"/>
  <!-- Forward pass: eager | torchscript | onnxruntime | onnxruntime_int8; "" keeps the yaml's (onnxruntime, CPU
       only) on the CPU and runs torchscript on a GPU. -->
  <arg name="runtime" default=""/>
  <!-- Flip test (true | false): each frame and its mirror image, about twice the detector's work; for a GPU or a
       CPU with time to spare. "" keeps the yaml's (false). -->
  <arg name="flip_test" default=""/>
  <!-- 3D lift: depth | ground_plane | auto (auto: the floor for cameras the gate forwards without depth, i.e.
       depth: "" in the gate overlay); "" keeps the yaml's (depth). The floor is z = 0 of ground_frame. -->
  <arg name="lift_mode" default=""/>
  <arg name="ground_frame" default=""/>
  <!-- Tracking frame: map (identities survive robot motion) or odom. -->
  <arg name="target_frame" default="map"/>

  <include file="$(find map_tracking)/launch/camera_gate.launch">
    <arg name="overlay" value="$(arg gate_overlay)"/>
  </include>

  <!-- The node name is the gate's detector name: it then reads /bbox_detector/rgbd as ~rgbd. -->
  <node pkg="map_tracking" type="detector" name="bbox_detector" output="screen">
    <rosparam command="load" file="$(find map_tracking)/config/detector.yaml"/>
    <param if="$(eval weights != '')" name="weights" value="$(arg weights)"/>
    <param if="$(eval model != '')" name="model" value="$(arg model)"/>
    <param if="$(eval task != '')" name="task" value="$(arg task)"/>
    <rosparam if="$(eval labels != '')" param="labels" subst_value="true">$(arg labels)</rosparam>
    <param name="device" value="$(arg device)"/>
    <param if="$(eval runtime != '')" name="runtime" value="$(arg runtime)"/>
    <param if="$(eval runtime == '' and device.startswith('cuda'))" name="runtime" value="torchscript"/>
    <param if="$(eval flip_test != '')" name="flip_test" value="$(arg flip_test)"/>
    <param if="$(eval lift_mode != '')" name="lift_mode" value="$(arg lift_mode)"/>
    <param if="$(eval ground_frame != '')" name="ground_frame" value="$(arg ground_frame)"/>
  </node>

  <include file="$(find map_tracking)/launch/map_transformer.launch">
    <arg name="detections_in" value="bbox_detector/detections"/>
    <arg name="target_frame" value="$(arg target_frame)"/>
  </include>

  <include file="$(find map_tracking)/launch/tracker.launch">
    <arg name="target_frame" value="$(arg target_frame)"/>
  </include>
</launch>
