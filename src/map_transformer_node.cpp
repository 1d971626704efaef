// rosrun map_tracking map_transformer: Detections from camera frames into ~target_frame (see
// map_tracking/ros/map_transformer.h and config/map_transformer.yaml).
#include "map_tracking/ros/map_transformer.h"

int main(int argc, char** argv)
{
  ros::init(argc, argv, "map_transformer");
  ros::NodeHandle nh, private_nh("~");
  try
  {
    map_tracking::ParamReader params(private_nh);
    const auto config = map_tracking::loadMapTransformerConfig(params);
    for (const auto& key : params.unknownKeys())
      ROS_WARN("map_transformer: unknown parameter %s (ignored; see config/map_transformer.yaml)", key.c_str());
    map_tracking::MapTransformer node(nh, private_nh, config);
    ros::spin();
  }
  catch (const std::exception& e)  // ParamError (key, value, allowed range), invalid topic names
  {
    ROS_FATAL("map_transformer: %s", e.what());
    return 1;
  }
  return 0;
}
