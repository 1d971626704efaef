<?xml version="1.0"?>
<!-- The people costmap alone: tracks in, costmap (nav_msgs/OccupancyGrid) and people_cloud
     (sensor_msgs/PointCloud2) out, for a costmap_2d static / obstacle layer or any planner.
       <include file="$(find map_tracking)/launch/tracker.launch"/>
       <include file="$(find map_tracking)/launch/people_costmap.launch"/>
     i.e. tracker -> tracks -> people_costmap -> costmap, people_cloud. -->
<launch>
  <!-- Parameter file (see config/people_costmap.yaml for every key, its units and default). -->
  <arg name="config" default="$(find map_tracking)/config/people_costmap.yaml"/>
  <!-- Optional overlay yaml loaded after the defaults (robot- or scenario-specific values). -->
  <arg name="overlay" default=""/>
  <!-- Node name. -->
  <arg name="name" default="people_costmap"/>
  <!-- Input: the tracker's tracks. -->
  <arg name="tracks" default="tracks"/>
  <!-- Outputs. -->
  <arg name="costmap" default="costmap"/>
  <arg name="people_cloud" default="people_cloud"/>
  <!-- Size of the rolling window / fixed map (m); empty keeps the config file's value. -->
  <arg name="width" default=""/>
  <arg name="height" default=""/>

  <node pkg="map_tracking" type="people_costmap" name="$(arg name)" output="screen">
    <rosparam command="load" file="$(arg config)"/>
    <rosparam if="$(eval overlay != '')" command="load" file="$(arg overlay)"/>
    <param if="$(eval width != '')" name="width" type="double" value="$(arg width)"/>
    <param if="$(eval height != '')" name="height" type="double" value="$(arg height)"/>
    <remap from="tracks" to="$(arg tracks)"/>
    <remap from="costmap" to="$(arg costmap)"/>
    <remap from="people_cloud" to="$(arg people_cloud)"/>
  </node>
</launch>
