<?xml version="1.0"?>
<!-- The camera gate's foundation demo (the demo.launch of issue 1; demo.launch now runs the simulated
     robot): two synthetic RGB-D cameras (front, back) feed the camera gate, which forwards them to two
     detector topics; a monitor reconfigures the gate through its services half-way, prints what flowed
     where, and ends the demo.
       roslaunch map_tracking gate_demo.launch duration:=10 -->
<launch>
  <!-- Demo length in seconds (the monitor exits after it, which ends the launch). -->
  <arg name="duration" default="10"/>
  <!-- Camera frame rate (Hz) and image size of the synthetic cameras. -->
  <arg name="rate" default="15"/>
  <arg name="width" default="320"/>
  <arg name="height" default="240"/>

  <group ns="front">
    <node pkg="map_tracking" type="synthetic_camera" name="driver">
      <param name="camera" value="front"/>
      <param name="rate" value="$(arg rate)"/>
      <param name="width" value="$(arg width)"/>
      <param name="height" value="$(arg height)"/>
    </node>
  </group>
  <group ns="back">
    <node pkg="map_tracking" type="synthetic_camera" name="driver">
      <param name="camera" value="back"/>
      <param name="rate" value="$(arg rate)"/>
      <param name="width" value="$(arg width)"/>
      <param name="height" value="$(arg height)"/>
      <!-- every 20th frame has a depth image of the wrong size: the gate drops it and says why -->
      <param name="bad_every" value="20"/>
    </node>
  </group>

  <include file="$(find map_tracking)/launch/camera_gate.launch">
    <arg name="overlay" value="$(find map_tracking)/config/demo_gate.yaml"/>
  </include>

  <node pkg="map_tracking" type="gate_demo_monitor" name="gate_demo_monitor" output="screen" required="true">
    <param name="duration" value="$(arg duration)"/>
    <rosparam param="add_at_half">[{camera: back, detector: pose_detector}]</rosparam>
    <rosparam param="remove_at_half">[{camera: front, detector: pose_detector}]</rosparam>
  </node>
</launch>
