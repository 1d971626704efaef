cmake_minimum_required(VERSION 3.10)
project(map_tracking)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
# -Wall -Werror on our own targets only (generated or third-party code is not held to it).
set(MAP_TRACKING_WARNINGS -Wall -Wextra -Werror)

find_package(catkin REQUIRED COMPONENTS
  diagnostic_msgs
  geometry_msgs
  message_filters
  message_generation
  roscpp
  rospy
  sensor_msgs
  std_msgs
  tf2
  tf2_geometry_msgs
  tf2_ros
  visualization_msgs
)

# Before generate_messages(): the Python package in src/map_tracking/ shares its name with the
# generated message module.
catkin_python_setup()

add_message_files(FILES
  CameraView.msg
  Connection.msg
  Detection.msg
  Detections.msg
  GroundTruthObject.msg
  GroundTruthView.msg
  Keypoint.msg
  RGBDFrame.msg
  Track.msg
  Tracks.msg
)
add_service_files(FILES
  AddConnection.srv
  ListConnections.srv
  RemoveConnection.srv
)
generate_messages(DEPENDENCIES geometry_msgs sensor_msgs std_msgs)

# setup.bash puts <workspace>/pydeps (onnxruntime, onnx: tools/install_pydeps.sh, run by `make build`) on
# PYTHONPATH; before catkin_package(), which writes the hooks.
catkin_add_env_hooks(50.map_tracking_pydeps SHELLS sh DIRECTORY ${PROJECT_SOURCE_DIR}/env-hooks)

catkin_package(
  INCLUDE_DIRS include
  CATKIN_DEPENDS
    diagnostic_msgs geometry_msgs message_filters message_runtime roscpp rospy sensor_msgs std_msgs
    tf2 tf2_geometry_msgs tf2_ros visualization_msgs
)

# ---------------------------------------------------------------------------------------------
# Tracker core (issue 3): the ROS-free C++/Eigen DeepSORT in the map frame and its Python bindings.
#   ${PROJECT_NAME}_tracking_core  static (PIC) library, links ONLY Eigen; defined before the global
#                                 include_directories() below so no ROS include dir reaches it
#   _tracking_core                 pybind11 module -> `from map_tracking.tracking import Tracker`
# ---------------------------------------------------------------------------------------------
find_package(Eigen3 REQUIRED)
add_library(${PROJECT_NAME}_tracking_core STATIC
  src/tracking/camera_view.cpp
  src/tracking/detection.cpp
  src/tracking/gating.cpp
  src/tracking/kalman_filter.cpp
  src/tracking/linear_assignment.cpp
  src/tracking/matching.cpp
  src/tracking/nn_matching.cpp
  src/tracking/reorder_buffer.cpp
  src/tracking/track.cpp
  src/tracking/tracker.cpp
)
set_target_properties(${PROJECT_NAME}_tracking_core PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_include_directories(${PROJECT_NAME}_tracking_core PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>)
target_link_libraries(${PROJECT_NAME}_tracking_core PUBLIC Eigen3::Eigen)
target_compile_options(${PROJECT_NAME}_tracking_core PRIVATE ${MAP_TRACKING_WARNINGS})

# catkin sets PYTHON_VERSION (an output); pybind11 wants its own variable for the interpreter to build
# for, and would otherwise warn and unset catkin's.
set(PYBIND11_PYTHON_VERSION ${PYTHON_VERSION})
find_package(pybind11 CONFIG REQUIRED)
pybind11_add_module(_tracking_core src/bindings/tracking_bindings.cpp)
target_link_libraries(_tracking_core PRIVATE ${PROJECT_NAME}_tracking_core)
target_compile_options(_tracking_core PRIVATE ${MAP_TRACKING_WARNINGS})
# Next to the generated message modules, so `map_tracking._tracking_core` imports from devel space.
set_target_properties(_tracking_core PROPERTIES
  LIBRARY_OUTPUT_DIRECTORY ${CATKIN_DEVEL_PREFIX}/${CATKIN_PACKAGE_PYTHON_DESTINATION})
install(TARGETS ${PROJECT_NAME}_tracking_core ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION})
install(TARGETS _tracking_core LIBRARY DESTINATION ${CATKIN_PACKAGE_PYTHON_DESTINATION})

include_directories(include ${catkin_INCLUDE_DIRS})

# ---------------------------------------------------------------------------------------------
# Python entry points
# ---------------------------------------------------------------------------------------------
catkin_install_python(PROGRAMS
  scripts/camera_gate
  scripts/gate_demo_monitor
  scripts/synthetic_camera
  scripts/bench_tracker
  scripts/bench_detector
  scripts/bench_pipeline
  scripts/detector
  scripts/evaluate_mot
  # demo pipeline (issue 5): SIMULATED detector, online evaluator, offline trials
  scripts/sim_detector
  scripts/mot_evaluator
  scripts/run_trials
  # RGB-D simulator (issue 5, section 1)
  scripts/rgbd_simulator
  # people costmap (issue 9): costmap (OccupancyGrid) and people_cloud (PointCloud2) from the tracks
  scripts/people_costmap
  # re-identification CNN (issue 6, section 3): training and rank-1/mAP evaluation
  scripts/train_reid
  scripts/eval_reid
  # CenterNet person detector (issue 6, sections 1-2): training and AP@0.5 evaluation
  scripts/train_detector
  scripts/eval_detector
  scripts/quantize_detector
  # real-data MOT benchmark (issue 7): PETS09-S2L1, TUD-Stadtmitte, Wildtrack vs SORT / DeepSORT
  scripts/benchmark_mot
  DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION}
)
install(DIRECTORY launch config DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})
# trained weights shipped with the package (issue 6), e.g. models/reid_mot.pt
install(DIRECTORY models DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})
install(DIRECTORY include/${PROJECT_NAME}/ DESTINATION ${CATKIN_PACKAGE_INCLUDE_DESTINATION})

# ---------------------------------------------------------------------------------------------
# ROS nodes (issue 3): map_transformer and tracker, thin roscpp adapters over ROS-free cores.
#   ${PROJECT_NAME}_transform_core  the transform math of map_transformer (links only Eigen)
#   ${PROJECT_NAME}_ros_common      parameter reading, the message-level Detections transform, the
#                                   per-kind warning throttle
#   ${PROJECT_NAME}_tracker_ros     the tracker adapter: conversions, markers, stamp-jump rule, node class
#   map_transformer, tracker        `rosrun map_tracking map_transformer` / `... tracker`
# ---------------------------------------------------------------------------------------------
add_library(${PROJECT_NAME}_transform_core src/transform/rigid_transform.cpp)
# ROS-free: only the package's include dir and Eigen (drop the directory-wide ROS include dirs).
set_property(TARGET ${PROJECT_NAME}_transform_core PROPERTY INCLUDE_DIRECTORIES "")
target_include_directories(${PROJECT_NAME}_transform_core PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>)
target_link_libraries(${PROJECT_NAME}_transform_core PUBLIC Eigen3::Eigen)
target_compile_options(${PROJECT_NAME}_transform_core PRIVATE ${MAP_TRACKING_WARNINGS})

add_library(${PROJECT_NAME}_ros_common src/ros/params.cpp src/ros/detections_transform.cpp src/ros/warn_throttle.cpp)
target_link_libraries(${PROJECT_NAME}_ros_common PUBLIC ${PROJECT_NAME}_transform_core ${catkin_LIBRARIES})
target_compile_options(${PROJECT_NAME}_ros_common PRIVATE ${MAP_TRACKING_WARNINGS})
add_dependencies(${PROJECT_NAME}_ros_common ${${PROJECT_NAME}_EXPORTED_TARGETS} ${catkin_EXPORTED_TARGETS})

add_executable(${PROJECT_NAME}_map_transformer src/map_transformer_node.cpp src/ros/map_transformer.cpp)
set_target_properties(${PROJECT_NAME}_map_transformer PROPERTIES OUTPUT_NAME map_transformer PREFIX "")
target_link_libraries(${PROJECT_NAME}_map_transformer ${PROJECT_NAME}_ros_common ${catkin_LIBRARIES})
target_compile_options(${PROJECT_NAME}_map_transformer PRIVATE ${MAP_TRACKING_WARNINGS})
add_dependencies(${PROJECT_NAME}_map_transformer ${${PROJECT_NAME}_EXPORTED_TARGETS} ${catkin_EXPORTED_TARGETS})

add_library(${PROJECT_NAME}_tracker_ros src/ros/tracker_ros.cpp src/ros/tracker_conversions.cpp src/ros/track_markers.cpp
  src/ros/stamp_jump.cpp)
target_link_libraries(${PROJECT_NAME}_tracker_ros PUBLIC ${PROJECT_NAME}_ros_common ${PROJECT_NAME}_tracking_core
  ${catkin_LIBRARIES})
target_compile_options(${PROJECT_NAME}_tracker_ros PRIVATE ${MAP_TRACKING_WARNINGS})
add_dependencies(${PROJECT_NAME}_tracker_ros ${${PROJECT_NAME}_EXPORTED_TARGETS} ${catkin_EXPORTED_TARGETS})

add_executable(${PROJECT_NAME}_tracker src/tracker_node.cpp)
set_target_properties(${PROJECT_NAME}_tracker PROPERTIES OUTPUT_NAME tracker PREFIX "")
target_link_libraries(${PROJECT_NAME}_tracker ${PROJECT_NAME}_tracker_ros ${catkin_LIBRARIES})
target_compile_options(${PROJECT_NAME}_tracker PRIVATE ${MAP_TRACKING_WARNINGS})
add_dependencies(${PROJECT_NAME}_tracker ${${PROJECT_NAME}_EXPORTED_TARGETS} ${catkin_EXPORTED_TARGETS})

install(TARGETS ${PROJECT_NAME}_transform_core ${PROJECT_NAME}_ros_common ${PROJECT_NAME}_map_transformer
  ${PROJECT_NAME}_tracker_ros ${PROJECT_NAME}_tracker
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION}
)

# ---------------------------------------------------------------------------------------------
# Tests: four tiers (gtest, pytest, rostest; bag regression arrives with the tracker).
# All of them are registered with CTest, so `ctest --output-on-failure` runs them and fails on
# any failure (`catkin_make run_tests` alone always exits 0).
# ---------------------------------------------------------------------------------------------
if(CATKIN_ENABLE_TESTING)
  if(NOT GTEST_FOUND)
    # catkin_add_gtest() silently does nothing without gtest: refuse to build a test tier that
    # would pass by not existing.
    message(FATAL_ERROR "GoogleTest not found: install libgtest-dev (make build does).")
  endif()
  find_package(rostest REQUIRED)

  # gtest tier: the C++ cores (the tracker issue adds its tests here).
  catkin_add_gtest(test_messages test/gtest/test_messages.cpp)
  target_compile_options(test_messages PRIVATE ${MAP_TRACKING_WARNINGS})
  target_link_libraries(test_messages GTest::gtest_main ${catkin_LIBRARIES})
  add_dependencies(test_messages ${PROJECT_NAME}_generate_messages_cpp)

  # gtest tier, ROS nodes (issue 3): transform math, the message-level Detections transform, the
  # tracker node's conversions and markers (no master needed).
  catkin_add_gtest(test_rigid_transform test/gtest/transform/test_rigid_transform.cpp)
  target_compile_options(test_rigid_transform PRIVATE ${MAP_TRACKING_WARNINGS})
  target_link_libraries(test_rigid_transform GTest::gtest_main ${PROJECT_NAME}_transform_core)
  catkin_add_gtest(test_detections_transform test/gtest/transform/test_detections_transform.cpp)
  target_compile_options(test_detections_transform PRIVATE ${MAP_TRACKING_WARNINGS})
  target_link_libraries(test_detections_transform GTest::gtest_main ${PROJECT_NAME}_ros_common)
  catkin_add_gtest(test_tracker_adapter test/gtest/ros/test_tracker_adapter.cpp)
  target_compile_options(test_tracker_adapter PRIVATE ${MAP_TRACKING_WARNINGS})
  target_link_libraries(test_tracker_adapter GTest::gtest_main ${PROJECT_NAME}_tracker_ros)
  # The roscpp nodes' documented yamls against their loaders' defaults (map_transformer's adapter is built in).
  catkin_add_gtest(test_node_yaml test/gtest/ros/test_node_yaml.cpp src/ros/map_transformer.cpp)
  target_compile_options(test_node_yaml PRIVATE ${MAP_TRACKING_WARNINGS})
  target_compile_definitions(test_node_yaml PRIVATE MAP_TRACKING_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  target_link_libraries(test_node_yaml GTest::gtest_main ${PROJECT_NAME}_tracker_ros ${catkin_LIBRARIES})

  # gtest tier, tracker core (issue 3): one test file per core class, one binary.
  catkin_add_gtest(test_tracking_core
    test/gtest/tracking/test_detection.cpp
    test/gtest/tracking/test_gating.cpp
    test/gtest/tracking/test_kalman_filter.cpp
    test/gtest/tracking/test_linear_assignment.cpp
    test/gtest/tracking/test_matching.cpp
    test/gtest/tracking/test_nn_matching.cpp
    test/gtest/tracking/test_reorder_buffer.cpp
    test/gtest/tracking/test_track.cpp
    test/gtest/tracking/test_tracker.cpp
    test/gtest/tracking/test_tracker_features.cpp
  )
  target_compile_options(test_tracking_core PRIVATE ${MAP_TRACKING_WARNINGS})
  target_link_libraries(test_tracking_core GTest::gtest_main ${PROJECT_NAME}_tracking_core)

  # pytest tier: the ROS-free Python cores (no master needed).
  set(_pytest_xml ${CATKIN_TEST_RESULTS_DIR}/${PROJECT_NAME}/pytest-python.xml)
  catkin_run_tests_target(pytest python pytest-python.xml
    COMMAND "${PYTHON_EXECUTABLE} -m pytest -q -p no:cacheprovider ${PROJECT_SOURCE_DIR}/test/python --junitxml=${_pytest_xml}"
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
  )

  # rostest tier: the real nodes against a real master.
  add_rostest(test/rostest/camera_gate.test)
  # Detector node (issue 4): random-weight CenterNet fed synthetic RGBDFrames.
  add_rostest(test/rostest/detector.test)
  # map_transformer + tracker (issue 3): static tf tree, scripted walk, tracks and markers out.
  add_rostest(test/rostest/tracker.test)
  add_rostest(test/rostest/tracker_replay.test)
  # ... under sim time jumping back (looping bag): clean resets; invalid parameters exit 1.
  add_rostest(test/rostest/tracker_time_jump.test)
  # ... and when stamps alone reset it (issue 25): one old message, a camera with a wrong clock, a small clock
  # step back do not; a bag looping without /clock does, after ~time_jump_evidence; with /clock too.
  add_rostest(test/rostest/tracker_stamp_jump.test)
  # Bag regression tier: a recorded simulator run through map_transformer and the tracker.
  add_rostest(test/rostest/bag_regression.test)
  # rgbd_simulator (issue 5): topics, encodings, frames, equal stamps, tf chain, ground truth, /clock.
  add_rostest(test/rostest/rgbd_simulator.test)
  # The whole demo pipeline (issues 5, 6): simulator -> gate -> CNN detector (shipped weights) -> map_transformer
  # -> tracker -> mot_evaluator on sim time; tracks near the people, MOTA floor, the evaluator's files.
  add_rostest(test/rostest/demo_pipeline.test)
  # ... with the SIMULATED detector (detector:=sim).
  add_rostest(test/rostest/demo_pipeline_sim.test)
  # make demo's launcher (issue 25): results last, no red "REQUIRED process has died", exit status 1 on failure.
  add_rostest(test/rostest/demo_launcher.test)
  # people_costmap (issue 9): scripted Tracks in, costmap and people_cloud checked.
  add_rostest(test/rostest/people_costmap.test)
  # Reliability (issue 10): bad input, faults and (behind MAP_TRACKING_LOAD_TESTS=1) load, per node.
  add_rostest(test/rostest/reliability_tracker.test)
  add_rostest(test/rostest/reliability_gate.test)
  add_rostest(test/rostest/reliability_detector.test)
  add_rostest(test/rostest/reliability_pipeline.test)
  add_rostest(test/rostest/reliability_simtime.test)

  # Every launch file parses, its nodes and packages exist and its args have values.
  find_package(roslaunch REQUIRED)
  roslaunch_add_file_check(launch)
endif()
