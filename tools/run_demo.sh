#!/bin/bash
# make demo: run the embedded default (launch/demo.launch) in the built workspace, headless: the simulated
# robot on sim time for `duration` s (default 30), then the evaluator prints frames, MOTA, MOTP, ID switches,
# fragmentations, IDF1 and the achieved rate of each node, and writes metrics.txt, metrics.json and
# trajectories.png to $DEMO_OUTPUT (default WS_DIR/demo_results).
# Usage: tools/run_demo.sh [WS_DIR] [roslaunch args..., e.g. duration:=60 people:=2 rviz:=true]
#        DEMO_SCREENSHOT=out.png tools/run_demo.sh [WS_DIR] ...   # rviz under Xvfb, screenshot after 20 s
set -eo pipefail
repo="$(cd "$(dirname "$0")/.." && pwd)"
ws="${1:-$repo/build/ws}"; shift || true
source "$repo/tools/ros_env.sh"
export ROS_HOME="${ROS_HOME:-$ws/ros_home}"
output="${DEMO_OUTPUT:-$ws/demo_results}"
# A private master on a free port, so the demo never talks to (or kills) a robot's roscore.
port=$(/usr/bin/python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
export ROS_MASTER_URI="http://localhost:$port"
source "$ws/devel/setup.bash"
if [[ -n "${DEMO_SCREENSHOT:-}" ]]; then
  exec "$repo/tools/demo_screenshot.sh" "$DEMO_SCREENSHOT" roslaunch -p "$port" map_tracking demo.launch \
    output_dir:="$output" rviz:=true "$@"
fi
# tools/demo_launch.py ends the launch once the evaluator has reported, prints the results last and exits
# non-zero when the evaluator or another node failed.
exec /usr/bin/python3 "$repo/tools/demo_launch.py" "$output" "$@"
