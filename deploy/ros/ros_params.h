// Reading private ROS parameters with a type and range check: a bad value stops the node with
// one line naming the parameter, the value and the valid range. C++17 (ROS translation units).
#pragma once

#include <ros/ros.h>

#include <cmath>
#include <csignal>
#include <cstdlib>
#include <limits>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace formation::deploy::ros_params {

inline std::string describe(XmlRpc::XmlRpcValue& v) {
  std::ostringstream s;
  v.write(s);
  return s.str();
}

inline double to_double(XmlRpc::XmlRpcValue& v, const std::string& key) {
  if (v.getType() == XmlRpc::XmlRpcValue::TypeDouble) return static_cast<double>(v);
  if (v.getType() == XmlRpc::XmlRpcValue::TypeInt) return static_cast<int>(v);
  throw std::invalid_argument("parameter ~" + key + " = " + describe(v) + " is not a number");
}

// Number in [lo, hi]; `default_value` when the parameter is absent.
inline double get_double(const ros::NodeHandle& nh, const std::string& key, double default_value,
                         double lo, double hi) {
  XmlRpc::XmlRpcValue v;
  if (!nh.getParam(key, v)) return default_value;
  const double x = to_double(v, key);
  if (!std::isfinite(x) || x < lo || x > hi) {
    std::ostringstream s;
    s << "parameter ~" << key << " = " << x << " is outside the valid range [" << lo << ", " << hi
      << "]";
    throw std::invalid_argument(s.str());
  }
  return x;
}

// A number in [lo, hi], or nothing when the parameter is absent or an empty string (how a launch
// file leaves a parameter unset: <param name="v_max" value="$(arg v_max)"/> with v_max "").
inline std::optional<double> get_optional_double(const ros::NodeHandle& nh, const std::string& key,
                                                 double lo, double hi) {
  XmlRpc::XmlRpcValue v;
  if (!nh.getParam(key, v)) return std::nullopt;
  if (v.getType() == XmlRpc::XmlRpcValue::TypeString && static_cast<std::string>(v).empty()) {
    return std::nullopt;
  }
  return get_double(nh, key, 0.0, lo, hi);
}

inline int get_int(const ros::NodeHandle& nh, const std::string& key, int default_value, int lo,
                   int hi, bool required = false) {
  XmlRpc::XmlRpcValue v;
  if (!nh.getParam(key, v)) {
    if (required)
      throw std::invalid_argument("parameter ~" + key + " is required (an integer in [" +
                                  std::to_string(lo) + ", " + std::to_string(hi) + "])");
    return default_value;
  }
  if (v.getType() != XmlRpc::XmlRpcValue::TypeInt) {
    throw std::invalid_argument("parameter ~" + key + " = " + describe(v) + " is not an integer");
  }
  const int x = static_cast<int>(v);
  if (x < lo || x > hi) {
    throw std::invalid_argument("parameter ~" + key + " = " + std::to_string(x) +
                                " is outside the valid range [" + std::to_string(lo) + ", " +
                                std::to_string(hi) + "]");
  }
  return x;
}

inline std::string get_string(const ros::NodeHandle& nh, const std::string& key,
                              const std::string& default_value, bool required = false) {
  XmlRpc::XmlRpcValue v;
  if (!nh.getParam(key, v)) {
    if (required) throw std::invalid_argument("parameter ~" + key + " is required (a string)");
    return default_value;
  }
  if (v.getType() != XmlRpc::XmlRpcValue::TypeString) {
    throw std::invalid_argument("parameter ~" + key + " = " + describe(v) + " is not a string");
  }
  return static_cast<std::string>(v);
}

// A string "a, b, c" or "[a, b, c]" as a list of number texts: `_name:=1,2` on a roscpp command
// line arrives as a string (roscpp parses only int, double and bool there).
inline XmlRpc::XmlRpcValue list_from_string(const std::string& key, const std::string& text) {
  XmlRpc::XmlRpcValue out;
  out.setSize(0);
  std::string body = text;
  const auto b = body.find_first_not_of(" \t[");
  const auto e = body.find_last_not_of(" \t]");
  body = b == std::string::npos ? std::string() : body.substr(b, e - b + 1);
  std::size_t start = 0;
  int index = 0;
  while (!body.empty() && start <= body.size()) {
    const std::size_t comma = body.find(',', start);
    const std::string item =
        body.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
    char* end = nullptr;
    const double x = std::strtod(item.c_str(), &end);
    if (end == item.c_str() || std::string(end).find_first_not_of(" \t") != std::string::npos) {
      throw std::invalid_argument("parameter ~" + key + " = '" + text + "': item '" + item +
                                  "' is not a number");
    }
    const bool integral = item.find_first_of(".eE") == std::string::npos;
    if (integral) {
      out[index++] = static_cast<int>(x);
    } else {
      out[index++] = x;
    }
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return out;
}

// The list parameter `key` as an XmlRpc array (invalid when unset: check `present` first): a string
// "[1, 2]" or a single number is accepted as a list too. Throws naming `what` the elements
// should be when it is anything else.
inline XmlRpc::XmlRpcValue get_list(const ros::NodeHandle& nh, const std::string& key,
                                    bool& present, const char* what) {
  XmlRpc::XmlRpcValue v;
  present = nh.getParam(key, v);
  if (!present) return XmlRpc::XmlRpcValue();
  if (v.getType() == XmlRpc::XmlRpcValue::TypeString) v = list_from_string(key, v);
  if (v.getType() == XmlRpc::XmlRpcValue::TypeInt ||
      v.getType() == XmlRpc::XmlRpcValue::TypeDouble) {
    XmlRpc::XmlRpcValue one;
    one[0] = v;  // `_name:=2` arrives as a number: a list of one
    v = one;
  }
  if (v.getType() != XmlRpc::XmlRpcValue::TypeArray) {
    throw std::invalid_argument("parameter ~" + key + " = " + describe(v) + " is not a list of " +
                                what);
  }
  return v;
}

// A list of numbers; `present` tells whether the parameter was set.
inline std::vector<double> get_double_list(const ros::NodeHandle& nh, const std::string& key,
                                           bool& present) {
  std::vector<double> out;
  XmlRpc::XmlRpcValue v = get_list(nh, key, present, "numbers");
  if (!present) return out;
  for (int k = 0; k < v.size(); ++k) {
    const double x = to_double(v[k], key + "[" + std::to_string(k) + "]");
    if (!std::isfinite(x)) {
      throw std::invalid_argument("parameter ~" + key + "[" + std::to_string(k) +
                                  "] is not finite");
    }
    out.push_back(x);
  }
  return out;
}

// A list of numbers given flat, [1, 2, 3, 4, 5, 6], or as a list of lists, [[1, 2, 3], [4, 5, 6]]
// (how a launch file joins per-robot arguments such as "[0.0, 0.0, 0.0]"), flattened in order.
inline std::vector<double> get_flattened_double_list(const ros::NodeHandle& nh,
                                                     const std::string& key, bool& present) {
  std::vector<double> out;
  XmlRpc::XmlRpcValue v = get_list(nh, key, present, "numbers or lists of numbers");
  if (!present) return out;
  for (int k = 0; k < v.size(); ++k) {
    const std::string item = key + "[" + std::to_string(k) + "]";
    std::vector<XmlRpc::XmlRpcValue> values;
    if (v[k].getType() == XmlRpc::XmlRpcValue::TypeArray) {
      for (int m = 0; m < v[k].size(); ++m) values.push_back(v[k][m]);
    } else {
      values.push_back(v[k]);
    }
    for (XmlRpc::XmlRpcValue& value : values) {
      const double x = to_double(value, item);
      if (!std::isfinite(x)) throw std::invalid_argument("parameter ~" + item + " is not finite");
      out.push_back(x);
    }
  }
  return out;
}

inline std::vector<int> get_int_list(const ros::NodeHandle& nh, const std::string& key,
                                     bool& present) {
  std::vector<int> out;
  XmlRpc::XmlRpcValue v = get_list(nh, key, present, "integers");
  if (!present) return out;
  for (int k = 0; k < v.size(); ++k) {
    if (v[k].getType() != XmlRpc::XmlRpcValue::TypeInt) {
      throw std::invalid_argument("parameter ~" + key + "[" + std::to_string(k) +
                                  "] = " + describe(v[k]) + " is not an integer");
    }
    out.push_back(static_cast<int>(v[k]));
  }
  return out;
}

// Waits for the master without creating a NodeHandle (which would block forever).
inline bool wait_for_master(double timeout_s,
                            const volatile std::sig_atomic_t* stop_flag = nullptr) {
  const ros::WallTime deadline = ros::WallTime::now() + ros::WallDuration(timeout_s);
  while (!ros::master::check()) {
    if (ros::WallTime::now() > deadline) return false;
    if (stop_flag != nullptr && *stop_flag) return false;
    ros::WallDuration(0.1).sleep();
  }
  return true;
}

}  // namespace formation::deploy::ros_params
