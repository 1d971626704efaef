#include "map_tracking/ros/params.h"

#include <ros/master.h>
#include <ros/param.h>

#include <algorithm>
#include <cmath>
#include <sstream>

namespace map_tracking
{
namespace
{

std::string typeName(const XmlRpc::XmlRpcValue& v)
{
  switch (v.getType())
  {
    case XmlRpc::XmlRpcValue::TypeBoolean:
      return "bool";
    case XmlRpc::XmlRpcValue::TypeInt:
      return "int";
    case XmlRpc::XmlRpcValue::TypeDouble:
      return "double";
    case XmlRpc::XmlRpcValue::TypeString:
      return "string";
    case XmlRpc::XmlRpcValue::TypeArray:
      return "list";
    case XmlRpc::XmlRpcValue::TypeStruct:
      return "map";
    default:
      return "other";
  }
}

std::string show(XmlRpc::XmlRpcValue v)
{
  std::ostringstream s;
  v.write(s);
  return s.str();
}

}  // namespace

ParamReader::ParamReader(const ros::NodeHandle& private_nh) : nh_(private_nh)
{
}

ParamReader::ParamReader(XmlRpc::XmlRpcValue values) : values_(std::move(values))
{
}

bool ParamReader::fetch(const std::string& key, XmlRpc::XmlRpcValue& value)
{
  if (nh_)
  {
    read_keys_.insert(nh_->resolveName(key));
    return nh_->getParam(key, value);
  }
  read_keys_.insert(key);
  if (!values_.hasMember(key))
  {
    return false;
  }
  value = values_[key];
  return true;
}

namespace
{
std::string text(double x)
{
  std::ostringstream s;
  s.precision(17);
  s << x;
  return s.str();
}
std::string text(int x)
{
  return std::to_string(x);
}
std::string text(bool x)
{
  return x ? "true" : "false";
}
std::string text(const std::string& x)
{
  return "'" + x + "'";
}
std::string text(const std::vector<std::string>& x)
{
  std::string out = "[";
  for (const auto& e : x)
  {
    out += (out.size() > 1 ? ", " : "") + text(e);
  }
  return out + "]";
}
}  // namespace

template <typename T>
T ParamReader::take(const std::string& key, const T& value)
{
  taken_[key] = text(value);
  return value;
}

double ParamReader::getDouble(const std::string& key, double def, double lo, double hi, bool lo_open, bool hi_open)
{
  XmlRpc::XmlRpcValue v;
  if (!fetch(key, v))
  {
    return take(key, def);
  }
  double x;
  if (v.getType() == XmlRpc::XmlRpcValue::TypeDouble)
  {
    x = static_cast<double>(v);
  }
  else if (v.getType() == XmlRpc::XmlRpcValue::TypeInt)
  {
    x = static_cast<int>(v);
  }
  else
  {
    throw ParamError(display(key) + " = " + show(v) + ": expected a number, got a " + typeName(v));
  }
  const bool below = lo_open ? !(x > lo) : !(x >= lo);
  const bool above = hi_open ? !(x < hi) : !(x <= hi);
  if (!std::isfinite(x) || below || above)
  {
    std::ostringstream s;
    s << display(key) << " = " << x << ": out of range; allowed " << (lo_open ? "(" : "[") << lo << ", " << hi
      << (hi_open ? ")" : "]");
    throw ParamError(s.str());
  }
  return take(key, x);
}

int ParamReader::getInt(const std::string& key, int def, int lo, int hi)
{
  XmlRpc::XmlRpcValue v;
  if (!fetch(key, v))
  {
    return take(key, def);
  }
  if (v.getType() != XmlRpc::XmlRpcValue::TypeInt)
  {
    throw ParamError(display(key) + " = " + show(v) + ": expected an integer, got a " + typeName(v));
  }
  const int x = static_cast<int>(v);
  if (x < lo || x > hi)
  {
    std::ostringstream s;
    s << display(key) << " = " << x << ": out of range; allowed [" << lo << ", " << hi << "]";
    throw ParamError(s.str());
  }
  return take(key, x);
}

bool ParamReader::getBool(const std::string& key, bool def)
{
  XmlRpc::XmlRpcValue v;
  if (!fetch(key, v))
  {
    return take(key, def);
  }
  if (v.getType() != XmlRpc::XmlRpcValue::TypeBoolean)
  {
    throw ParamError(display(key) + " = " + show(v) + ": expected true or false, got a " + typeName(v));
  }
  return take(key, static_cast<bool>(v));
}

std::string ParamReader::getString(const std::string& key, const std::string& def, bool allow_empty)
{
  XmlRpc::XmlRpcValue v;
  if (!fetch(key, v))
  {
    return take(key, def);
  }
  if (v.getType() != XmlRpc::XmlRpcValue::TypeString)
  {
    throw ParamError(display(key) + " = " + show(v) + ": expected a string, got a " + typeName(v));
  }
  const std::string x = static_cast<std::string>(v);
  if (x.empty() && !allow_empty)
  {
    throw ParamError(display(key) + " = '': must not be empty");
  }
  return take(key, x);
}

std::string ParamReader::getFrameId(const std::string& key, const std::string& def)
{
  const std::string frame = getString(key, def);
  if (frame[0] == '/')
  {
    throw ParamError(display(key) + " = '" + frame +
                     "': tf2 frame ids must not start with '/'; allowed: a frame name such as 'map' or 'odom'");
  }
  return frame;
}

std::string ParamReader::getChoice(const std::string& key, const std::string& def,
                                   const std::vector<std::string>& allowed)
{
  const std::string x = getString(key, def, true);
  if (std::find(allowed.begin(), allowed.end(), x) == allowed.end())
  {
    std::string list;
    for (const auto& a : allowed)
    {
      list += (list.empty() ? "" : ", ") + a;
    }
    throw ParamError(display(key) + " = '" + x + "': not allowed; allowed: " + list);
  }
  return x;
}

std::vector<std::string> ParamReader::getStringList(const std::string& key, const std::vector<std::string>& def)
{
  XmlRpc::XmlRpcValue v;
  if (!fetch(key, v))
  {
    return take(key, def);
  }
  std::vector<std::string> out;
  if (v.getType() == XmlRpc::XmlRpcValue::TypeString)
  {
    out.push_back(static_cast<std::string>(v));
  }
  else if (v.getType() == XmlRpc::XmlRpcValue::TypeArray)
  {
    for (int i = 0; i < v.size(); ++i)
    {
      if (v[i].getType() != XmlRpc::XmlRpcValue::TypeString)
      {
        throw ParamError(display(key) + " = " + show(v) + ": expected a list of strings, entry " + std::to_string(i) +
                         " is a " + typeName(v[i]));
      }
      out.push_back(static_cast<std::string>(v[i]));
    }
  }
  else
  {
    throw ParamError(display(key) + " = " + show(v) + ": expected a list of strings, got a " + typeName(v));
  }
  for (const auto& s : out)
  {
    if (s.empty())
    {
      throw ParamError(display(key) + " = " + show(v) + ": entries must not be empty");
    }
  }
  return take(key, out);
}

std::vector<std::string> ParamReader::unknownKeys() const
{
  std::vector<std::string> names;
  std::vector<std::string> unknown;
  if (!nh_)
  {
    if (values_.getType() == XmlRpc::XmlRpcValue::TypeStruct)
    {
      XmlRpc::XmlRpcValue values = values_;
      for (const auto& kv : values)
      {
        if (!read_keys_.count(kv.first))
        {
          unknown.push_back(kv.first);
        }
      }
    }
    return unknown;
  }
  if (!ros::param::getParamNames(names))
  {
    return unknown;
  }
  const std::string prefix = nh_->getNamespace() + "/";
  for (const auto& name : names)
  {
    if (name.compare(0, prefix.size(), prefix) != 0)
    {
      continue;
    }
    // A key counts as read when it or one of its parents was read (lists/maps are read whole).
    bool known = false;
    for (const auto& k : read_keys_)
    {
      if (name == k || name.compare(0, k.size() + 1, k + "/") == 0)
      {
        known = true;
        break;
      }
    }
    if (!known)
    {
      unknown.push_back(name);
    }
  }
  return unknown;
}

}  // namespace map_tracking
