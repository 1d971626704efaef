<?xml version="1.0"?>
<!-- map_transformer alone: Detections from a camera optical frame into the tracking frame.
     Needs tf (robot_state_publisher / static transforms from the cameras' optical frames to the
     tracking frame, and a localiser or odometry for map / odom).

     Composed pipeline, two detectors (each serves every camera the gate connects to it; see
     launch/robot.launch):
       <include file="$(find map_tracking)/launch/map_transformer.launch">
         <arg name="input_topics" value="[bbox_detector/detections, pose_detector/detections]"/>
       </include>
       <include file="$(find map_tracking)/launch/tracker.launch"/>
     i.e. detector (<detector>/detections, camera optical frame) -> map_transformer (detections_in or
     ~input_topics) -> detections (map) -> tracker -> tracks, markers. -->
<launch>
  <!-- Parameter file (see config/map_transformer.yaml for every key, its units and default). -->
  <arg name="config" default="$(find map_tracking)/config/map_transformer.yaml"/>
  <!-- Optional overlay yaml loaded after the defaults (robot-specific values). -->
  <arg name="overlay" default=""/>
  <!-- Node name. -->
  <arg name="name" default="map_transformer"/>
  <!-- Input: one detector's Detections topic (camera optical frame), remapped onto detections_in. -->
  <arg name="detections_in" default="bbox_detector/detections"/>
  <!-- Several inputs at once instead: a yaml list of topics; empty uses detections_in. -->
  <arg name="input_topics" default=""/>
  <!-- Output topic for the tracker (tracking frame). -->
  <arg name="detections" default="detections"/>
  <!-- Tracking frame ("map" or e.g. "odom"); empty keeps the config file's value. -->
  <arg name="target_frame" default=""/>

  <node pkg="map_tracking" type="map_transformer" name="$(arg name)" output="screen">
    <rosparam command="load" file="$(arg config)"/>
    <rosparam if="$(eval overlay != '')" command="load" file="$(arg overlay)"/>
    <rosparam if="$(eval input_topics != '')" param="input_topics" subst_value="true">$(arg input_topics)</rosparam>
    <param if="$(eval target_frame != '')" name="target_frame" value="$(arg target_frame)"/>
    <remap from="detections_in" to="$(arg detections_in)"/>
    <remap from="detections" to="$(arg detections)"/>
  </node>
</launch>
