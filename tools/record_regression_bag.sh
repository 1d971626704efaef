#!/bin/bash
# Re-record the bag of the bag regression test (test/data/sim_regression.bag): 12 s of sim time of the
# demo pipeline with 3 people, keeping the simulated detector's detections (32-d embeddings), tf, /clock
# and the ground truth. Run after a change that should change the recording, then commit the bag.
# Usage: tools/record_regression_bag.sh [WS_DIR]
set -eo pipefail
repo="$(cd "$(dirname "$0")/.." && pwd)"
ws="${1:-$repo/build/ws}"
bag="$repo/test/data/sim_regression.bag"
source "$repo/tools/ros_env.sh"
export ROS_HOME="${ROS_HOME:-$ws/ros_home}"
port=$(/usr/bin/python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
export ROS_MASTER_URI="http://localhost:$port"
source "$ws/devel/setup.bash"
rm -f "$bag"
roslaunch -p "$port" map_tracking demo.launch detector:=sim duration:=12 people:=3 seed:=7 embedding_dim:=32 \
  output_dir:="$ws/regression_recording" record_bag:="$bag"
rosbag info "$bag"
