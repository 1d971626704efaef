#include <map_tracking/tracking/camera_view.h>

#include <cmath>
#include <sstream>
#include <string>

namespace map_tracking
{
namespace tracking
{

std::string CameraView::validate() const
{
  if (!valid)
    return std::string();
  std::ostringstream s;
  if (!(std::isfinite(fx) && fx > 0.0 && std::isfinite(fy) && fy > 0.0))
    s << "fx, fy: " << fx << ", " << fy << " (finite, > 0 px)";
  else if (!(std::isfinite(cx) && std::isfinite(cy)))
    s << "cx, cy: " << cx << ", " << cy << " (finite px)";
  else if (width <= 0 || height <= 0)
    s << "width, height: " << width << ", " << height << " (> 0 px)";
  else if (!(std::isfinite(min_range) && min_range >= 0.0 && max_range > min_range))
    s << "min_range, max_range: " << min_range << ", " << max_range << " (0 <= min < max, m)";
  else if (!camera_to_frame.matrix().allFinite())
    s << "camera pose is not finite";
  return s.str();
}

bool CameraView::sees(const Eigen::Vector3d& p, double margin_fraction) const
{
  if (!valid)
    return false;
  const Eigen::Vector3d c = toCamera(p);
  if (!(c.z() >= min_range && c.z() <= max_range))
    return false;
  const double u = fx * c.x() / c.z() + cx;
  const double v = fy * c.y() / c.z() + cy;
  const double margin = margin_fraction * width;
  return u >= margin && u <= width - margin && v >= 0.0 && v <= height;
}

bool occluded(const CameraView& view, const Eigen::Vector3d& p, const std::vector<Eigen::Vector3d>& occluders,
              double half_width, double depth_gap)
{
  if (!view.valid)
    return false;
  const Eigen::Vector3d c = view.toCamera(p);
  if (!(c.z() > 0.0))
    return false;
  const double bearing = std::atan2(c.x(), c.z());
  for (const Eigen::Vector3d& q : occluders)
  {
    const Eigen::Vector3d o = view.toCamera(q);
    if (!(o.z() > 0.0) || o.z() > c.z() - depth_gap)
      continue;
    if (std::abs(std::atan2(o.x(), o.z()) - bearing) <= std::atan2(half_width, o.z()))
      return true;
  }
  return false;
}

}  // namespace tracking
}  // namespace map_tracking
