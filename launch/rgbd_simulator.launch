<?xml version="1.0"?>
<!-- The RGB-D simulator alone: a robot with front and back cameras in a hallway among walking people.
     Topics (relative to ns): <camera>/color/image_raw, <camera>/aligned_depth_to_color/image_raw, both
     camera_info, <camera>/ground_truth_view, ground_truth; tf map -> odom -> base_link -> cameras. -->
<launch>
  <!-- Parameter file (see config/rgbd_simulator.yaml for every key). -->
  <arg name="config" default="$(find map_tracking)/config/rgbd_simulator.yaml"/>
  <!-- Optional overlay yaml loaded after the defaults (other cameras, a robot path, ...). -->
  <arg name="overlay" default=""/>
  <!-- true: the simulator publishes /clock and every node runs on its sim time (sets /use_sim_time). -->
  <arg name="use_sim_time" default="false"/>
  <!-- Sim seconds per wall second (sim time only; below 1 when the machine cannot keep up). -->
  <arg name="rate_factor" default="1.0"/>
  <!-- Seed of everything random: same seed, same images and ground truth. -->
  <arg name="seed" default="0"/>
  <!-- Number of people. -->
  <arg name="people" default="4"/>
  <!-- Node name and namespace of its topics. -->
  <arg name="name" default="rgbd_simulator"/>
  <arg name="ns" default="/"/>

  <param name="/use_sim_time" value="$(arg use_sim_time)"/>
  <node pkg="map_tracking" type="rgbd_simulator" name="$(arg name)" ns="$(arg ns)" output="screen">
    <rosparam command="load" file="$(arg config)"/>
    <rosparam if="$(eval overlay != '')" command="load" file="$(arg overlay)"/>
    <param name="use_sim_time" value="$(arg use_sim_time)"/>
    <param name="rate_factor" value="$(arg rate_factor)"/>
    <param name="seed" value="$(arg seed)"/>
    <param name="people/count" value="$(arg people)"/>
  </node>
</launch>
