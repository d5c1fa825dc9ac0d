#include "yaml_fields.h"

#include "yaml_screen.h"

#include <cmath>
#include <fstream>

#include <fmt/format.h>
#include <opencv2/core/eigen.hpp>

namespace omniloc::data::detail {

YamlFile::YamlFile(const std::filesystem::path& path) : file_(path.string()) {
  if (!std::filesystem::exists(path)) throw InputError(file_, 0, "", "no such file");
  {
    std::ifstream in(path, std::ios::binary);
    screenYaml(in, file_);  // OpenCV 4.6's parser hangs on some malformed input: only omniloc's grammar reaches it
  }
  try {
    fs_.open(file_, cv::FileStorage::READ);
  } catch (const cv::Exception& e) {
    throw InputError(file_, 0, "", fmt::format("not valid OpenCV YAML: {}", e.err));
  } catch (const std::exception& e) {  // the parser can fail inside the standard library
    throw InputError(file_, 0, "", fmt::format("not valid OpenCV YAML: {}", e.what()));
  }
  if (!fs_.isOpened()) throw InputError(file_, 0, "", "cannot open as OpenCV FileStorage YAML");
  // FileNode::operator[] asserts on anything but a map.
  if (!fs_.root().isMap()) throw InputError(file_, 0, "", "top level must be a map of key: value");
}

void YamlFile::fail(const std::string& field, const std::string& reason) const {
  throw InputError(file_, 0, field, reason);
}

cv::FileNode YamlFile::node(const std::string& key) const {
  cv::FileNode n = fs_[key];
  if (n.empty()) fail(key, "missing");
  return n;
}

namespace {
bool readReal(const cv::FileNode& n, double& out) {
  if (!n.isReal() && !n.isInt()) return false;
  out = static_cast<double>(n);
  return true;
}
}  // namespace

double YamlFile::number(const std::string& key) const {
  double v = 0;
  if (!readReal(node(key), v)) fail(key, "not a number");
  if (!std::isfinite(v)) fail(key, "not finite");
  return v;
}

double YamlFile::positive(const std::string& key) const {
  double v = number(key);
  if (!(v > 0)) fail(key, fmt::format("must be positive, got {}", v));
  return v;
}

double YamlFile::numberIn(const cv::FileNode& parent, const std::string& key,
                          const std::string& prefix) const {
  if (!parent.isMap()) fail(prefix.empty() ? key : prefix.substr(0, prefix.size() - 1), "must be a map");
  cv::FileNode n = parent[key];
  if (n.empty()) fail(prefix + key, "missing");
  double v = 0;
  if (!readReal(n, v)) fail(prefix + key, "not a number");
  if (!std::isfinite(v)) fail(prefix + key, "not finite");
  return v;
}

std::string YamlFile::text(const std::string& key) const {
  cv::FileNode n = node(key);
  if (!n.isString()) fail(key, "not a string");
  return static_cast<std::string>(n);
}

std::string YamlFile::textIn(const cv::FileNode& parent, const std::string& key, const std::string& prefix) const {
  if (!parent.isMap()) fail(prefix.empty() ? key : prefix.substr(0, prefix.size() - 1), "must be a map");
  cv::FileNode n = parent[key];
  if (n.empty()) fail(prefix + key, "missing");
  if (!n.isString()) fail(prefix + key, "not a string");
  return static_cast<std::string>(n);
}

std::vector<double> YamlFile::numbers(const std::string& key) const {
  cv::FileNode n = node(key);
  if (!n.isSeq()) fail(key, "must be a sequence of numbers");
  std::vector<double> out;
  for (int i = 0; i < static_cast<int>(n.size()); ++i) {
    double v = 0;
    if (!readReal(n[i], v)) fail(fmt::format("{}[{}]", key, i), "not a number");
    if (!std::isfinite(v)) fail(fmt::format("{}[{}]", key, i), "not finite");
    out.push_back(v);
  }
  return out;
}

Eigen::MatrixXd YamlFile::matrix(const std::string& key, int rows, int cols) const {
  cv::FileNode n = node(key);
  const std::string kNotMatrix = "not an OpenCV matrix (!!opencv-matrix with rows, cols, dt, data)";
  // The size is checked before OpenCV allocates it (a fuzzed rows x cols asks for gigabytes).
  if (!n.isMap() || !n["rows"].isInt() || !n["cols"].isInt() || !n["dt"].isString()) fail(key, kNotMatrix);
  const int file_rows = static_cast<int>(n["rows"]), file_cols = static_cast<int>(n["cols"]);
  if (file_rows != rows || file_cols != cols)
    fail(key, fmt::format("must be {}x{}, got {}x{}", rows, cols, file_rows, file_cols));
  cv::Mat m;
  try {
    n >> m;
  } catch (const cv::Exception&) {
    fail(key, kNotMatrix);
  }
  if (m.empty()) fail(key, kNotMatrix);
  if (m.rows != rows || m.cols != cols)
    fail(key, fmt::format("must be {}x{}, got {}x{}", rows, cols, m.rows, m.cols));
  cv::Mat md;
  m.convertTo(md, CV_64F);
  if (!cv::checkRange(md)) fail(key, "contains NaN or infinity");
  Eigen::MatrixXd out;
  cv::cv2eigen(md, out);
  return out;
}

}  // namespace omniloc::data::detail
