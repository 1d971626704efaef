#!/bin/bash
# Build the private catkin workspace (default build/ws) with this repository as its only package.
# Usage: tools/build_ws.sh [WS_DIR] [extra catkin_make targets, e.g. tests]
set -eo pipefail
repo="$(cd "$(dirname "$0")/.." && pwd)"
ws="${1:-$repo/build/ws}"; shift || true
source "$repo/tools/ros_env.sh"
# The workspace's copy of the package is a folder of links to the repository's top-level entries,
# all but build/ and dot-files: a link to the whole repository would contain the workspace itself,
# and roslaunch's file search (which follows links) would recurse into it without end.
pkg="$ws/src/map_tracking"
[[ -L "$pkg" ]] && rm "$pkg"
mkdir -p "$pkg"
find "$pkg" -mindepth 1 -maxdepth 1 -type l -delete
for entry in "$repo"/*; do
  [[ "$(basename "$entry")" == build ]] || ln -s "$entry" "$pkg/"
done
# onnxruntime and onnx (not Debian packages) into the private folder $ws/pydeps; a no-op when up to date.
"$repo/tools/install_pydeps.sh" "$ws"
cd "$ws"
start=$(date +%s)
catkin_make -DPYTHON_EXECUTABLE=/usr/bin/python3 -DPython3_EXECUTABLE=/usr/bin/python3 \
  -DCMAKE_BUILD_TYPE=Release -j"$(nproc)" all "$@"
echo "build_ws: workspace $ws built in $(( $(date +%s) - start )) s; use: source $ws/devel/setup.bash"
