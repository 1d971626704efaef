<?xml version="1.0"?>
<!-- make demo: the embedded default. A simulated robot (front and back RGB-D cameras 0.82 m high) parked
     in a hallway among walking people, on sim time, through the whole pipeline:
       rgbd_simulator -> camera_gate (front, back -> bbox_detector, open at start) -> bbox_detector
       (the package's own CenterNet on the rendered images, re-ID CNN embeddings) -> map_transformer -> tracker
                                                                         -> mot_evaluator, people_costmap
     detector:=sim swaps the CNN for the SIMULATED detector (detections from ground truth, not images;
     node sim_detector), e.g. to test the tracker alone.
     The evaluator is required: after `duration` s of sim time it prints frames, MOTA, MOTP, ID switches,
     fragmentations, IDF1 and the achieved rate of every stage, writes metrics.txt, metrics.json and
     trajectories.png to `output_dir`, and ends the demo.
       roslaunch map_tracking demo.launch                      # headless, 30 s of sim time
       roslaunch map_tracking demo.launch rviz:=true duration:=0   # watch it in rviz until Ctrl-C -->
<launch>
  <!-- Seconds of sim time before the evaluator reports and ends the demo; 0 = run until Ctrl-C. -->
  <arg name="duration" default="30"/>
  <!-- Where the evaluator writes its files. -->
  <arg name="output_dir" default="$(optenv ROS_HOME /tmp)/demo_results"/>
  <!-- true: open rviz with config/demo.rviz (map, robot tf, camera images, detections, tracks, costmap). -->
  <arg name="rviz" default="false"/>
  <arg name="rviz_config" default="$(find map_tracking)/config/demo.rviz"/>
  <!-- Simulator: seed, number of people, sim seconds per wall second, and an overlay of
       config/rgbd_simulator.yaml (default: config/demo_simulator.yaml, half-resolution ray casting). -->
  <arg name="seed" default="0"/>
  <arg name="people" default="4"/>
  <arg name="rate_factor" default="1.0"/>
  <arg name="sim_overlay" default="$(find map_tracking)/config/demo_simulator.yaml"/>
  <!-- false: the demo goes on after the evaluator has reported (tests read its files meanwhile; make demo's
       launcher, tools/demo_launch.py, ends it itself, without roslaunch's red "REQUIRED process has died"). -->
  <arg name="evaluator_required" default="true"/>
  <!-- screen or log: where the evaluator's output goes (make demo prints its metrics.txt at the end instead). -->
  <arg name="evaluator_output" default="screen"/>
  <!-- cnn: the CenterNet detector node (bbox_detector, config/detector.yaml + config/demo_detector.yaml);
       sim: the SIMULATED detector (sim_detector, config/sim_detector.yaml). -->
  <arg name="detector" default="cnn"/>
  <arg name="detector_name" value="$(eval 'sim_detector' if detector == 'sim' else 'bbox_detector')"/>
  <!-- cnn: appearance embedder of the detector (cnn = models/reid_mot.pt, histogram, none = motion only);
       "" keeps config/demo_detector.yaml's. -->
  <arg name="embedder" default=""/>
  <!-- sim: length of the simulated detector's appearance embeddings (0 = none: motion-only association). -->
  <arg name="embedding_dim" default="128"/>
  <!-- true: run people_costmap on the tracks (costmap OccupancyGrid + people_cloud, shown in rviz). -->
  <arg name="people_costmap" default="true"/>
  <!-- A bag file to record the run's detections, tf, clock and ground truth into (no images: a few
       hundred kB for 10 s); "" records nothing. tools/record_regression_bag.sh uses it. -->
  <arg name="record_bag" default=""/>

  <include file="$(find map_tracking)/launch/rgbd_simulator.launch">
    <arg name="use_sim_time" value="true"/>
    <arg name="seed" value="$(arg seed)"/>
    <arg name="people" value="$(arg people)"/>
    <arg name="rate_factor" value="$(arg rate_factor)"/>
    <arg name="overlay" value="$(arg sim_overlay)"/>
  </include>

  <include file="$(find map_tracking)/launch/camera_gate.launch">
    <arg name="overlay" value="$(find map_tracking)/config/demo_$(arg detector)_gate.yaml"/>
  </include>

  <!-- The node name is the gate's detector name: it reads /<detector_name>/rgbd as ~rgbd. -->
  <node if="$(eval detector == 'cnn')" pkg="map_tracking" type="detector" name="bbox_detector" output="screen">
    <rosparam command="load" file="$(find map_tracking)/config/detector.yaml"/>
    <rosparam command="load" file="$(find map_tracking)/config/demo_detector.yaml"/>
    <param if="$(eval embedder != '')" name="embedder" value="$(arg embedder)"/>
  </node>
  <node if="$(eval detector == 'sim')" pkg="map_tracking" type="sim_detector" name="sim_detector" output="screen">
    <rosparam command="load" file="$(find map_tracking)/config/sim_detector.yaml"/>
    <param name="seed" value="$(arg seed)"/>
    <param name="embedding_dim" value="$(arg embedding_dim)"/>
  </node>

  <include file="$(find map_tracking)/launch/map_transformer.launch">
    <arg name="detections_in" value="$(arg detector_name)/detections"/>
  </include>

  <include file="$(find map_tracking)/launch/tracker.launch"/>

  <!-- A 16 x 8 m window around the robot: the whole 14 x 5 m hallway. -->
  <include if="$(arg people_costmap)" file="$(find map_tracking)/launch/people_costmap.launch">
    <arg name="width" value="16.0"/>
    <arg name="height" value="8.0"/>
  </include>

  <node pkg="map_tracking" type="mot_evaluator" name="mot_evaluator" output="$(arg evaluator_output)"
        required="$(arg evaluator_required)">
    <rosparam command="load" file="$(find map_tracking)/config/mot_evaluator.yaml"/>
    <param name="duration" value="$(arg duration)"/>
    <param name="output_dir" value="$(arg output_dir)"/>
    <rosparam param="rate_topics" subst_value="true">[front/color/image_raw, back/color/image_raw,
      $(arg detector_name)/rgbd, $(arg detector_name)/detections, detections, tracks]</rosparam>
  </node>

  <node if="$(eval record_bag != '')" pkg="rosbag" type="record" name="record"
        args="--lz4 -O $(arg record_bag) /clock /tf /tf_static /$(arg detector_name)/detections /ground_truth"/>

  <node if="$(arg rviz)" pkg="rviz" type="rviz" name="rviz" args="-d $(arg rviz_config)"/>
</launch>
