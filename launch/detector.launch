<?xml version="1.0"?>
<!-- One CenterNet detector node. It reads ~rgbd, which is where the camera gate sends frames for the detector
     named $(arg name) when both run in the same namespace. -->
<launch>
  <!-- Node name = the gate's detector name (e.g. bbox_detector, pose_detector). -->
  <arg name="name" default="bbox_detector"/>
  <!-- Parameter file (see config/detector.yaml for every key). -->
  <arg name="config" default="$(find map_tracking)/config/detector.yaml"/>
  <!-- Optional overlay yaml loaded after the defaults (e.g. a pose detector: model dla34, task multi_pose). -->
  <arg name="overlay" default=""/>
  <!-- Checkpoint path (required here or in the yaml; see ~weights), or "random" for tests/benchmarks only.
       "" keeps the yaml value. -->
  <arg name="weights" default=""/>
  <!-- cpu, cuda or cuda:N; "" keeps the yaml value. -->
  <arg name="device" default=""/>
  <!-- Forward pass (eager | torchscript | onnxruntime | onnxruntime_int8); "" keeps the yaml value, except that
       device:=cuda... runs torchscript (onnxruntime, the yaml's, is the CPU build here). -->
  <arg name="runtime" default=""/>
  <!-- Flip test (true | false; about twice the detector's work); "" keeps the yaml value. -->
  <arg name="flip_test" default=""/>

  <node pkg="map_tracking" type="detector" name="$(arg name)" output="screen" required="false">
    <rosparam command="load" file="$(arg config)"/>
    <rosparam if="$(eval overlay != '')" command="load" file="$(arg overlay)"/>
    <param if="$(eval weights != '')" name="weights" value="$(arg weights)"/>
    <param if="$(eval device != '')" name="device" value="$(arg device)"/>
    <param if="$(eval runtime != '')" name="runtime" value="$(arg runtime)"/>
    <param if="$(eval runtime == '' and device.startswith('cuda'))" name="runtime" value="torchscript"/>
    <param if="$(eval flip_test != '')" name="flip_test" value="$(arg flip_test)"/>
  </node>
</launch>
