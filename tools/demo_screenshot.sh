#!/bin/bash
# Run a command (a launch with rviz:=true) on a virtual X display and save a screenshot of the whole screen
# after DEMO_SCREENSHOT_DELAY s (default 20) of wall time. Needs xvfb and imagemagick (Debian: xvfb,
# imagemagick) and rviz. Usage: tools/demo_screenshot.sh OUT.png COMMAND [ARGS...]
set -eo pipefail
out="$1"; shift
command -v Xvfb >/dev/null && command -v import >/dev/null || { echo "demo_screenshot: needs Xvfb and imagemagick's import (apt-get install xvfb imagemagick)" >&2; exit 2; }
command -v rviz >/dev/null || { echo "demo_screenshot: rviz is not installed (apt-get install rviz)" >&2; exit 2; }
display=":$(( 90 + RANDOM % 100 ))"
Xvfb "$display" -screen 0 1400x900x24 -nolisten tcp >/dev/null 2>&1 &
xvfb_pid=$!
trap 'kill "$xvfb_pid" 2>/dev/null || true' EXIT
export DISPLAY="$display" LIBGL_ALWAYS_SOFTWARE=1
sleep 1
"$@" &
launch_pid=$!
sleep "${DEMO_SCREENSHOT_DELAY:-20}"
import -window root "$out" && echo "demo_screenshot: wrote $out"
wait "$launch_pid" || true
