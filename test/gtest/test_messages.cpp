// The C++ side of the message contract: what the tracker and transformer (roscpp) rely on.
#include <gtest/gtest.h>

#include <type_traits>

#include <map_tracking/Detection.h>
#include <map_tracking/Detections.h>
#include <map_tracking/ListConnections.h>
#include <map_tracking/RGBDFrame.h>
#include <map_tracking/Track.h>
#include <map_tracking/Tracks.h>

TEST(Messages, CovariancesAreFixedSizeRowMajorArrays)
{
  map_tracking::Detection detection;
  EXPECT_EQ(detection.position_covariance.size(), 9u);
  map_tracking::Track track;
  EXPECT_EQ(track.covariance.size(), 36u);
  static_assert(std::is_same<decltype(detection.position_covariance)::value_type, double>::value,
                "position_covariance must be float64");
}

TEST(Messages, TrackStatesAreDistinctConstants)
{
  EXPECT_NE(map_tracking::Track::TENTATIVE, map_tracking::Track::CONFIRMED);
  map_tracking::Track track;
  EXPECT_EQ(track.state, map_tracking::Track::TENTATIVE) << "a default-constructed track is tentative";
}

TEST(Messages, DetectionsRoundTripThroughSerialization)
{
  map_tracking::Detections in;
  in.header.frame_id = "front_color_optical_frame";
  in.header.stamp = ros::Time(12, 500);
  in.camera = "front";
  in.detector = "bbox_detector";
  map_tracking::Detection d;
  d.label = "person";
  d.score = 0.75f;
  d.position.z = 3.5;
  d.position_covariance[8] = 0.04;
  d.embedding = {0.6f, 0.8f};
  map_tracking::Keypoint k;
  k.name = "nose";
  k.valid = true;
  d.keypoints.push_back(k);
  in.detections.push_back(d);

  std::vector<uint8_t> buffer(ros::serialization::serializationLength(in));
  ros::serialization::OStream out_stream(buffer.data(), buffer.size());
  ros::serialization::serialize(out_stream, in);
  map_tracking::Detections out;
  ros::serialization::IStream in_stream(buffer.data(), buffer.size());
  ros::serialization::deserialize(in_stream, out);

  EXPECT_EQ(out, in);
  ASSERT_EQ(out.detections.size(), 1u);
  EXPECT_EQ(out.detections[0].keypoints[0].name, "nose");
  EXPECT_DOUBLE_EQ(out.detections[0].position_covariance[8], 0.04);
}

TEST(Messages, ListConnectionsCarriesCounters)
{
  map_tracking::ListConnections::Response response;
  map_tracking::Connection connection;
  connection.frames_forwarded = 3;
  response.connections.push_back(connection);
  EXPECT_EQ(response.connections[0].frames_forwarded, 3u);
}
