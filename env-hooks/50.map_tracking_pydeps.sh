# Sourced by the workspace's setup.sh: puts <workspace>/pydeps (tools/install_pydeps.sh: onnxruntime, onnx;
# not Debian packages) on PYTHONPATH, after the ROS paths, when the folder exists.
_map_tracking_pydeps="$(dirname "$CATKIN_ENV_HOOK_WORKSPACE")/pydeps"
if [ -d "$_map_tracking_pydeps" ]; then
  case ":$PYTHONPATH:" in
    *":$_map_tracking_pydeps:"*) ;;
    *) PYTHONPATH="${PYTHONPATH:+$PYTHONPATH:}$_map_tracking_pydeps"; export PYTHONPATH ;;
  esac
fi
unset _map_tracking_pydeps
