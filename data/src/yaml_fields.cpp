#include "yaml_fields.h"

#include <cmath>

#include <fmt/format.h>
#include <opencv2/core/eigen.hpp>

namespace omniloc::data::detail {

YamlFile::YamlFile(const std::filesystem::path& path) : file_(path.string()) {
  if (!std::filesystem::exists(path)) throw InputError(file_, 0, "", "no such file");
  try {
    fs_.open(file_, cv::FileStorage::READ);
  } catch (const cv::Exception& e) {
    throw InputError(file_, 0, "", fmt::format("not valid OpenCV YAML: {}", e.err));
  }
  if (!fs_.isOpened()) throw InputError(file_, 0, "", "cannot open as OpenCV FileStorage YAML");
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
  cv::FileNode n = parent[key];
  if (n.empty()) fail(prefix + key, "missing");
  double v = 0;
  if (!readReal(n, v)) fail(prefix + key, "not a number");
  if (!std::isfinite(v)) fail(prefix + key, "not finite");
  return v;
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
  cv::Mat m;
  try {
    n >> m;
  } catch (const cv::Exception&) {
    fail(key, "not an OpenCV matrix (!!opencv-matrix with rows, cols, dt, data)");
  }
  if (m.empty()) fail(key, "not an OpenCV matrix (!!opencv-matrix with rows, cols, dt, data)");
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
