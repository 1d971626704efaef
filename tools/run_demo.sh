#!/bin/bash
# make demo: run the embedded default (launch/demo.launch) in the built workspace.
# Usage: tools/run_demo.sh [WS_DIR] [roslaunch args...]
set -eo pipefail
repo="$(cd "$(dirname "$0")/.." && pwd)"
ws="${1:-$repo/build/ws}"; shift || true
source "$repo/tools/ros_env.sh"
export ROS_HOME="${ROS_HOME:-$ws/ros_home}"
# A private master on a free port, so the demo never talks to (or kills) a robot's roscore.
port=$(/usr/bin/python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
export ROS_MASTER_URI="http://localhost:$port"
source "$ws/devel/setup.bash"
exec roslaunch -p "$port" map_tracking demo.launch "$@"
