#!/bin/bash
# Build the private catkin workspace (default build/ws) with this repository as its only package.
# Usage: tools/build_ws.sh [WS_DIR] [extra catkin_make targets, e.g. tests]
set -eo pipefail
repo="$(cd "$(dirname "$0")/.." && pwd)"
ws="${1:-$repo/build/ws}"; shift || true
source "$repo/tools/ros_env.sh"
mkdir -p "$ws/src"
ln -sfn "$repo" "$ws/src/map_tracking"
cd "$ws"
start=$(date +%s)
catkin_make -DPYTHON_EXECUTABLE=/usr/bin/python3 -DPython3_EXECUTABLE=/usr/bin/python3 \
  -DCMAKE_BUILD_TYPE=Release -j"$(nproc)" all "$@"
echo "build_ws: workspace $ws built in $(( $(date +%s) - start )) s; use: source $ws/devel/setup.bash"
