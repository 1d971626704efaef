<?xml version="1.0"?>
<!-- The global tracker alone: Detections in the tracking frame in, tracks and rviz markers out.

     Composed pipeline (a robot launch includes these files; detectors publish
     <detector>/detections in their camera optical frames):
       <include file="$(find map_tracking)/launch/map_transformer.launch">
         <arg name="detections_in" value="bbox_detector/detections"/>
       </include>
       <include file="$(find map_tracking)/launch/tracker.launch"/>
     i.e. detector -> map_transformer (detections_in) -> detections (map) -> tracker -> tracks, markers.
     Several detectors / cameras: map_transformer's input_topics arg takes a list. -->
<launch>
  <!-- Parameter file (see config/tracker.yaml for every key, its units and default). -->
  <arg name="config" default="$(find map_tracking)/config/tracker.yaml"/>
  <!-- Optional overlay yaml loaded after the defaults (robot- or scenario-specific values). -->
  <arg name="overlay" default=""/>
  <!-- Node name. -->
  <arg name="name" default="tracker"/>
  <!-- Input: Detections already in the tracking frame (map_transformer's output). -->
  <arg name="detections" default="detections"/>
  <!-- Outputs. -->
  <arg name="tracks" default="tracks"/>
  <arg name="markers" default="markers"/>
  <!-- Tracking frame ("map" or e.g. "odom"); empty keeps the config file's value. Must match
       map_transformer's target_frame. -->
  <arg name="target_frame" default=""/>

  <node pkg="map_tracking" type="tracker" name="$(arg name)" output="screen">
    <rosparam command="load" file="$(arg config)"/>
    <rosparam if="$(eval overlay != '')" command="load" file="$(arg overlay)"/>
    <param if="$(eval target_frame != '')" name="target_frame" value="$(arg target_frame)"/>
    <remap from="detections" to="$(arg detections)"/>
    <remap from="tracks" to="$(arg tracks)"/>
    <remap from="markers" to="$(arg markers)"/>
  </node>
</launch>
