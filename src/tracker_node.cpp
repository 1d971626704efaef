// rosrun map_tracking tracker: the global map-frame tracker (see map_tracking/ros/tracker_ros.h
// and config/tracker.yaml).
#include "map_tracking/ros/tracker_ros.h"

int main(int argc, char** argv)
{
  ros::init(argc, argv, "tracker");
  ros::NodeHandle nh, private_nh("~");
  try
  {
    map_tracking::ParamReader params(private_nh);
    const auto config = map_tracking::loadTrackerNodeConfig(params);
    for (const auto& key : params.unknownKeys())
      ROS_WARN("tracker: unknown parameter %s (ignored; see config/tracker.yaml)", key.c_str());
    map_tracking::TrackerRos node(nh, private_nh, config);
    ros::spin();
  }
  catch (const std::exception& e)  // ParamError (key, value, allowed range), invalid topic names
  {
    ROS_FATAL("tracker: %s", e.what());
    return 1;
  }
  return 0;
}
