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
)

# Before generate_messages(): the Python package in src/map_tracking/ shares its name with the
# generated message module.
catkin_python_setup()

add_message_files(FILES
  Connection.msg
  Detection.msg
  Detections.msg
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

catkin_package(
  INCLUDE_DIRS include
  CATKIN_DEPENDS
    diagnostic_msgs geometry_msgs message_filters message_runtime roscpp rospy sensor_msgs std_msgs
)

include_directories(include ${catkin_INCLUDE_DIRS})

# ---------------------------------------------------------------------------------------------
# Python entry points
# ---------------------------------------------------------------------------------------------
catkin_install_python(PROGRAMS
  scripts/camera_gate
  scripts/gate_demo_monitor
  scripts/synthetic_camera
  DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION}
)
install(DIRECTORY launch config DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})
install(DIRECTORY include/${PROJECT_NAME}/ DESTINATION ${CATKIN_PACKAGE_INCLUDE_DESTINATION})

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

  # pytest tier: the ROS-free Python cores (no master needed).
  set(_pytest_xml ${CATKIN_TEST_RESULTS_DIR}/${PROJECT_NAME}/pytest-python.xml)
  catkin_run_tests_target(pytest python pytest-python.xml
    COMMAND "${PYTHON_EXECUTABLE} -m pytest -q -p no:cacheprovider ${PROJECT_SOURCE_DIR}/test/python --junitxml=${_pytest_xml}"
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
  )

  # rostest tier: the real nodes against a real master.
  add_rostest(test/rostest/camera_gate.test)
endif()
