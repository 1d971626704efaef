<?xml version="1.0"?>
<!-- The camera gate alone. Connections from ~connections open at start; more through
     rosservice call /camera_gate/add_connection "{camera: front, detector: bbox_detector}". -->
<launch>
  <!-- Parameter file (see config/camera_gate.yaml for every key). -->
  <arg name="config" default="$(find map_tracking)/config/camera_gate.yaml"/>
  <!-- Optional overlay yaml loaded after the defaults (robot-specific cameras, connections). -->
  <arg name="overlay" default=""/>
  <!-- Node name: services are /<name>/add_connection etc. in the root namespace. -->
  <arg name="name" default="camera_gate"/>

  <node pkg="map_tracking" type="camera_gate" name="$(arg name)" output="screen">
    <rosparam command="load" file="$(arg config)"/>
    <rosparam if="$(eval overlay != '')" command="load" file="$(arg overlay)"/>
  </node>
</launch>
