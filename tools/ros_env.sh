# Sourced by the tools: the environment ROS 1 from Debian runs in.
# ROS runs on /usr/bin/python3; a pyenv (or venv) interpreter first on PATH has no rospy.
PATH="$(printf '%s' "$PATH" | tr ':' '\n' | grep -v -e pyenv -e '/\.venv/' | paste -sd: -)"
export PATH
unset PYTHONHOME VIRTUAL_ENV
export ROS_HOSTNAME="${ROS_HOSTNAME:-localhost}"
export ROS_PYTHON_VERSION=3
