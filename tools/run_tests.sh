#!/bin/bash
# Build the tests and run every tier (gtest, pytest, rostest) through CTest, then print one
# summary over all test cases. Exits non-zero when anything failed.
# Usage: tools/run_tests.sh [WS_DIR]
set -eo pipefail
repo="$(cd "$(dirname "$0")/.." && pwd)"
ws="${1:-$repo/build/ws}"
"$repo/tools/build_ws.sh" "$ws" tests
source "$repo/tools/ros_env.sh"
# Tests write logs and run files under their own ROS_HOME, never ~/.ros.
export ROS_HOME="$ws/ros_home"
export ROS_LOG_DIR="$ROS_HOME/log"
mkdir -p "$ROS_HOME"
# The detector's exported ONNX networks go to the workspace, not ~/.cache.
export MAP_TRACKING_CACHE="$ws/cache"
results="$ws/build/test_results/map_tracking"
rm -rf "$results"
start=$(date +%s)
cd "$ws/build"
set +e
ctest --output-on-failure
ctest_rc=$?
set -e
echo "run_tests: ctest finished in $(( $(date +%s) - start )) s (rc $ctest_rc)"
/usr/bin/python3 "$repo/tools/test_summary.py" "$results"
summary_rc=$?
[[ $ctest_rc -eq 0 && $summary_rc -eq 0 ]]
