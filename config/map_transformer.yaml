# map_transformer -- private parameters (~). Loaded by launch/map_transformer.launch.
# Every key is optional; the values below are the defaults. A value of the wrong type or out of range
# stops the node at start-up with a FATAL message naming the key, the value and what is allowed.
#
# Topics (relative, resolved in the node's namespace; wire them with <remap>):
#   in:  detections_in  (map_tracking/Detections in a camera optical frame, stamp = image capture time)
#        or every topic of ~input_topics when that list is not empty
#   out: detections     (map_tracking/Detections in ~target_frame, same stamp, for the tracker)
#        detection_markers (visualization_msgs/MarkerArray, only while subscribed: a sphere list per camera
#                        and detector at the transformed positions, for rviz)
#        /diagnostics   (diagnostic_msgs/DiagnosticArray: counters of received / published / dropped)

# target_frame: the tracking frame every position, covariance, keypoint and orientation is transformed
#   into, at the header (image) stamp. "map" (default) or "odom" (no jumps from relocalisation, but drift).
#   A tf2 frame id: no leading '/'.
target_frame: map

# input_topics: list of Detections topics to transform, e.g. [front/bbox_detector/detections,
#   back/bbox_detector/detections]. Empty (default): the single topic "detections_in", remapped in the
#   launch file. Each topic gets its own tf filter queue.
input_topics: []

# transform_timeout: longest time (s, ROS time) a message waits for its transform before it is dropped
#   with a throttled warning naming its frame (counted in messages_dropped_no_transform). Allowed (0, 10].
#   Default 0.5: tf of a moving base arrives within a few tens of ms; a map->odom published by a
#   localiser at a low rate may need more.
transform_timeout: 0.5

# queue_size: messages (per input topic) that may wait for their transform at once; when the queue is
#   full the oldest is dropped and counted. Also the subscriber queue. Allowed [1, 1000]. Default 30
#   (2 s of one 15 Hz camera).
queue_size: 30

# tf_cache_time: length (s) of the tf history kept by the buffer; messages older than the newest tf
#   by more than this can never be transformed and are dropped at once. Allowed [1, 3600] and larger
#   than transform_timeout. Default 10.
tf_cache_time: 10.0

# diagnostics_period: seconds (wall time) between two /diagnostics messages. Allowed (0, 60]. Default 1.
#   Level WARN when messages or detections were dropped during the last period.
diagnostics_period: 1.0

# warn_throttle: seconds (wall time) between two repeated warnings of the same kind (dropped messages,
#   NaN detections). Allowed [0, 3600]; 0 logs every drop. Default 5.
warn_throttle: 5.0
