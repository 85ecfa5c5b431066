#include "pipeline/core/camera_info.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <fstream>
#include <set>
#include <sstream>
#include <vector>

#include "pipeline/core/check.h"
#include "pipeline/core/config.h"
#include "pipeline/core/file_io.h"

namespace pb {

namespace {

// Shortest text that parses back to the same double.
std::string Num(double x) {
  std::array<char, 32> buf{};
  auto [end, ec] = std::to_chars(buf.data(), buf.data() + buf.size(), x);
  PB_CHECK(ec == std::errc(), "cannot format " << x);
  return std::string(buf.data(), end);
}

void WriteMatrix(std::ostream& os, const char* key, int rows, int cols,
                 const std::vector<double>& data) {
  os << key << ":\n  rows: " << rows << "\n  cols: " << cols << "\n  data: [";
  for (std::size_t i = 0; i < data.size(); ++i) os << (i ? ", " : "") << Num(data[i]);
  os << "]\n";
}

// Builds "file:line: key: problem" errors; lines are 1-based, yaml-cpp marks 0-based.
class Reader {
 public:
  explicit Reader(const std::filesystem::path& path) : path_(path.string()) {}

  [[noreturn]] void Fail(const YAML::Node& at, const std::string& key,
                         const std::string& problem) const {
    std::ostringstream os;
    os << path_;
    if (at.IsDefined() && at.Mark().line >= 0) os << ":" << at.Mark().line + 1;
    os << ": " << key << ": " << problem;
    throw InputError(os.str());
  }

  YAML::Node Get(const YAML::Node& map, const std::string& key, const std::string& name) const {
    YAML::Node node = map[key];
    if (!node.IsDefined()) Fail(map, name, "missing key");
    return node;
  }

  template <typename T>
  T Scalar(const YAML::Node& node, const std::string& name, const char* what) const {
    if (!node.IsScalar()) Fail(node, name, std::string("expected ") + what);
    try {
      return node.as<T>();
    } catch (const YAML::Exception&) {
      Fail(node, name, std::string("expected ") + what + ", got '" + node.Scalar() + "'");
    }
  }

  void RejectUnknown(const YAML::Node& map, const std::string& prefix,
                     const std::set<std::string>& known) const {
    for (const auto& kv : map) {
      const std::string key = kv.first.as<std::string>();
      if (!known.count(key)) {
        std::string list;
        for (const auto& k : known) list += (list.empty() ? "" : ", ") + k;
        Fail(kv.first, prefix + key, "unknown key (expected one of: " + list + ")");
      }
    }
  }

  // A {rows, cols, data} matrix; rows/cols are checked against the expected shape when
  // given (expect_rows > 0), and data must hold rows * cols numbers.
  std::vector<double> Matrix(const YAML::Node& root, const std::string& key, int expect_rows,
                             int expect_cols) const {
    YAML::Node m = Get(root, key, key);
    if (!m.IsMap()) Fail(m, key, "expected a map with rows, cols and data");
    RejectUnknown(m, key + ".", {"rows", "cols", "data"});
    const int rows = Scalar<int>(Get(m, "rows", key + ".rows"), key + ".rows", "an integer");
    const int cols = Scalar<int>(Get(m, "cols", key + ".cols"), key + ".cols", "an integer");
    if (expect_rows > 0 && (rows != expect_rows || cols != expect_cols)) {
      Fail(m, key,
           "expected " + std::to_string(expect_rows) + "x" + std::to_string(expect_cols) +
               ", got " + std::to_string(rows) + "x" + std::to_string(cols));
    }
    if (rows < 0 || cols < 0) Fail(m, key, "rows and cols must not be negative");
    YAML::Node data = Get(m, "data", key + ".data");
    if (!data.IsSequence()) Fail(data, key + ".data", "expected a list of numbers");
    if (data.size() != static_cast<std::size_t>(rows * cols)) {
      Fail(data, key + ".data",
           "expected " + std::to_string(rows * cols) + " numbers (rows x cols), got " +
               std::to_string(data.size()));
    }
    std::vector<double> values;
    values.reserve(data.size());
    for (const auto& x : data) {
      const double value = Scalar<double>(x, key + ".data", "a number");
      if (!std::isfinite(value)) Fail(x, key + ".data", "numbers must be finite");
      values.push_back(value);
    }
    return values;
  }

 private:
  std::string path_;
};

bool Near(double a, double b) { return std::abs(a - b) <= 1e-9 * std::max(1.0, std::abs(b)); }

}  // namespace

void WriteCameraInfoYaml(const std::filesystem::path& path, const CameraIntrinsics& k,
                         const std::string& camera_name) {
  PB_CHECK(k.width > 0 && k.height > 0 && k.fx > 0.0 && k.fy > 0.0 && std::isfinite(k.fx) &&
               std::isfinite(k.fy) && std::isfinite(k.cx) && std::isfinite(k.cy),
           path.string() << ": bad intrinsics " << k.width << "x" << k.height << " fx = " << k.fx
                         << " fy = " << k.fy);
  std::ostringstream os;
  os << "image_width: " << k.width << "\n";
  os << "image_height: " << k.height << "\n";
  {
    // The emitter quotes a name only where YAML would read it as something else ("",
    // "null", "123", "a: b"), so plain names look as in ROS files.
    YAML::Emitter name;
    name << camera_name;
    os << "camera_name: " << name.c_str() << "\n";
  }
  WriteMatrix(os, "camera_matrix", 3, 3, {k.fx, 0, k.cx, 0, k.fy, k.cy, 0, 0, 1});
  os << "distortion_model: plumb_bob\n";
  WriteMatrix(os, "distortion_coefficients", 1, 5, {0, 0, 0, 0, 0});
  WriteMatrix(os, "rectification_matrix", 3, 3, {1, 0, 0, 0, 1, 0, 0, 0, 1});
  WriteMatrix(os, "projection_matrix", 3, 4, {k.fx, 0, k.cx, 0, 0, k.fy, k.cy, 0, 0, 0, 1, 0});

  WriteFile(path, os.str());
}

CameraIntrinsics ReadCameraInfoYaml(const std::filesystem::path& path, std::string* camera_name) {
  const Reader r(path);
  const YAML::Node root = ParseYamlText(ReadConfigFile(path, "camera_info file"), path);
  if (!root.IsMap()) {
    throw InputError(path.string() + ": expected a camera_info map (image_width, ...)");
  }
  r.RejectUnknown(root, "",
                  {"image_width", "image_height", "camera_name", "camera_matrix",
                   "distortion_model", "distortion_coefficients", "rectification_matrix",
                   "projection_matrix"});

  CameraIntrinsics k;
  const YAML::Node width = r.Get(root, "image_width", "image_width");
  const YAML::Node height = r.Get(root, "image_height", "image_height");
  k.width = r.Scalar<int>(width, "image_width", "an integer");
  k.height = r.Scalar<int>(height, "image_height", "an integer");
  if (k.width <= 0) r.Fail(width, "image_width", "must be positive");
  if (k.height <= 0) r.Fail(height, "image_height", "must be positive");

  const YAML::Node name = r.Get(root, "camera_name", "camera_name");
  const std::string name_value =
      name.IsNull() ? std::string() : r.Scalar<std::string>(name, "camera_name", "a string");

  const YAML::Node k_node = root["camera_matrix"];
  const std::vector<double> K = r.Matrix(root, "camera_matrix", 3, 3);
  k.fx = K[0];
  k.fy = K[4];
  k.cx = K[2];
  k.cy = K[5];
  if (!(k.fx > 0.0) || !(k.fy > 0.0)) {
    r.Fail(k_node["data"], "camera_matrix", "fx and fy must be positive");
  }
  if (K[1] != 0.0) r.Fail(k_node["data"], "camera_matrix", "skew must be 0 (pinhole model)");
  if (K[3] != 0.0 || K[6] != 0.0 || K[7] != 0.0 || K[8] != 1.0) {
    r.Fail(k_node["data"], "camera_matrix", "must be [fx 0 cx; 0 fy cy; 0 0 1]");
  }

  const YAML::Node model = r.Get(root, "distortion_model", "distortion_model");
  const std::string model_value = r.Scalar<std::string>(model, "distortion_model", "a string");
  if (model_value.empty()) r.Fail(model, "distortion_model", "must not be empty");
  // The model name does not matter when every coefficient is zero, so any is accepted.
  const YAML::Node d_node = root["distortion_coefficients"];
  const std::vector<double> D = r.Matrix(root, "distortion_coefficients", 0, 0);
  for (double d : D) {
    if (d != 0.0) {
      r.Fail(d_node["data"], "distortion_coefficients",
             "must all be zero: the pipeline assumes an undistorted pinhole camera; rectify "
             "the images and give the camera_info of the rectified images");
    }
  }

  const YAML::Node r_node = root["rectification_matrix"];
  const std::vector<double> R = r.Matrix(root, "rectification_matrix", 3, 3);
  const std::array<double, 9> kIdentity = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  for (int i = 0; i < 9; ++i) {
    if (!Near(R[i], kIdentity[i])) {
      r.Fail(r_node["data"], "rectification_matrix",
             "must be the identity (a monocular camera, not one side of a stereo pair)");
    }
  }

  const YAML::Node p_node = root["projection_matrix"];
  const std::vector<double> P = r.Matrix(root, "projection_matrix", 3, 4);
  const std::array<double, 12> expected_P = {k.fx, 0, k.cx, 0, 0, k.fy, k.cy, 0, 0, 0, 1, 0};
  for (int i = 0; i < 12; ++i) {
    if (!Near(P[i], expected_P[i])) {
      r.Fail(p_node["data"], "projection_matrix",
             "must equal [camera_matrix | 0] (element " + std::to_string(i) + " is " +
                 Num(P[i]) + ", expected " + Num(expected_P[i]) + ")");
    }
  }

  if (camera_name) *camera_name = name_value;
  return k;
}

}  // namespace pb
