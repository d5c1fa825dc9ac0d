#include "yaml_fields.h"

#include <cmath>
#include <fstream>
#include <vector>

#include <fmt/format.h>
#include <opencv2/core/eigen.hpp>

namespace omniloc::data::detail {

YamlFile::YamlFile(const std::filesystem::path& path) : file_(path.string()) {
  if (!std::filesystem::exists(path)) throw InputError(file_, 0, "", "no such file");
  // OpenCV 4.6's YAML parser loops forever on some text after a "---" document marker
  // (found by fuzzing, tests/fuzz): omniloc's files never need any, so such lines are refused.
  // It also hangs on some indentation (a line indented between two open block levels), on an
  // indented document marker and on a top level that is not a map; all are refused here,
  // outside flow collections ([ ], { }), whose continuation lines may stand at any indentation.
  {
    std::ifstream in(path, std::ios::binary);
    std::string line;
    int flow_depth = 0;            // open '[' and '{', across lines
    int map_depth = 0;             // open '{' (flow mappings), across lines
    std::vector<size_t> levels;    // indentation of the open block levels
    for (int number = 1; std::getline(in, line); ++number) {
      while (!line.empty() && line.back() == '\r') line.pop_back();
      if (number == 1 && line.rfind('%', 0) == 0) continue;  // the directive %YAML:1.0: not content
      const size_t indent = line.find_first_not_of(' ');
      if (indent != std::string::npos && line[indent] == '%')
        throw InputError(file_, number, "", "a % directive may only stand at the start of the first line");
      const bool blank = indent == std::string::npos || line[indent] == '#';
      const bool marker = !blank && line.compare(indent, 3, "---") == 0;
      if (marker) {
        if (indent > 0) throw InputError(file_, number, "", "the document marker --- must start its line");
        const size_t rest = line.find_first_not_of(" \t", 3);
        if (rest != std::string::npos && line[rest] != '#')
          throw InputError(file_, number, "", "the document marker --- must stand alone on its line");
      }
      if (!blank && !marker && flow_depth == 0) {
        bool closed = false;  // the line closes a deeper level...
        while (!levels.empty() && levels.back() > indent) {
          levels.pop_back();
          closed = true;
        }
        if (levels.empty() || levels.back() < indent) {
          if (closed)  // ...but does not return to an enclosing one
            throw InputError(file_, number, "", "indentation does not match any enclosing level");
          levels.push_back(indent);
        }
        const char c = line[indent];  // a top-level sequence or flow collection can hang the parser too
        if (levels.size() == 1 && (c == '[' || c == '{' || c == '-'))
          throw InputError(file_, number, "", "top level must be a map of key: value");
      }
      for (char c : line) {
        if ((static_cast<unsigned char>(c) < 0x20 && c != '\t') || c == 0x7f)
          throw InputError(file_, number, "", "control character in the line");
      }
      for (char c : line) {
        if (c == '#' || c == '"' || c == '\'') break;  // comments and quoted text: not scanned further
        if (c == '`' || c == '@')  // YAML's reserved indicators; omniloc's files use neither
          throw InputError(file_, number, "", fmt::format("reserved character '{}'", c));
        if ((c == '{' || c == '[') && map_depth > 0)
          throw InputError(file_, number, "", "collections nested inside a { } mapping are not supported");
        if (c == '{') ++map_depth;
        if (c == '}' && map_depth > 0) --map_depth;
        if (c == '{' || c == '[') ++flow_depth;
        if ((c == '}' || c == ']') && flow_depth > 0) --flow_depth;
      }
    }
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
