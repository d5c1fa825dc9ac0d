#pragma once
// Private: typed, validated access to OpenCV FileStorage YAML fields. Every failure names the
// file and the field; FileStorage gives no line numbers for nodes, so the line is omitted.

#include <omniloc/data/error.h>

#include <Eigen/Core>
#include <filesystem>
#include <string>

#include <opencv2/core.hpp>

namespace omniloc::data::detail {

class YamlFile {
 public:
  explicit YamlFile(const std::filesystem::path& path);

  bool has(const std::string& key) const { return !fs_[key].empty(); }
  cv::FileNode node(const std::string& key) const;
  double number(const std::string& key) const;
  double positive(const std::string& key) const;
  double numberIn(const cv::FileNode& parent, const std::string& key, const std::string& prefix) const;
  std::string text(const std::string& key) const;  // a string value
  std::string textIn(const cv::FileNode& parent, const std::string& key, const std::string& prefix) const;
  std::vector<double> numbers(const std::string& key) const;
  Eigen::MatrixXd matrix(const std::string& key, int rows, int cols) const;
  [[noreturn]] void fail(const std::string& field, const std::string& reason) const;

 private:
  std::string file_;
  cv::FileStorage fs_;
};

}  // namespace omniloc::data::detail
