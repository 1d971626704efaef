"""The camera's view a detector node puts into its Detections messages (map_tracking/CameraView), shared by the
CNN detector and the simulated detector: the colour camera's intrinsics and image size, the identity pose (the
detections are in the optical frame; map_transformer moves both to the map) and the depth range."""
from map_tracking.msg import CameraView


def camera_view_msg(K, width: int, height: int, min_range: float, max_range: float) -> CameraView:
    """A CameraView from a row-major 3x3 K (camera_info.K); width 0 (no view) when K or the size is unusable."""
    view = CameraView()
    view.pose.orientation.w = 1.0
    k = [float(v) for v in K] if K is not None and len(K) == 9 else None
    if not k or not (k[0] > 0 and k[4] > 0) or not (width > 0 and height > 0):
        return view
    view.width, view.height = int(width), int(height)
    view.fx, view.fy, view.cx, view.cy = k[0], k[4], k[2], k[5]
    view.min_range, view.max_range = float(min_range), float(max_range)
    return view


__all__ = ['camera_view_msg']
