#include "yaml_screen.h"

#include <cctype>
#include <cstddef>
#include <optional>
#include <vector>

#include <fmt/format.h>

namespace omniloc::data::detail {
namespace {

constexpr size_t kMaxLevels = 4;
constexpr long kMaxMatrixSide = 10000;
constexpr long kMaxMatrixElements = 1000000;
constexpr size_t npos = std::string::npos;

bool isKeyStart(char c) { return std::isalpha(static_cast<unsigned char>(c)) || c == '_'; }
bool isKeyChar(char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_'; }
bool isPlainChar(char c) {
  return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '.' || c == '+' || c == '-';
}
std::string shown(char c) {
  const auto u = static_cast<unsigned char>(c);
  return u < 0x20 || u >= 0x7f ? fmt::format("\\x{:02x}", u) : std::string(1, c);
}

class Screen {
 public:
  explicit Screen(const std::string& file) : file_(file) {}
  void line(std::string text, int number);
  void finish();

 private:
  struct Level {  // an open block: its indentation and kind
    size_t indent;
    bool seq;
    bool matrix;      // the map under "key: !!opencv-matrix"
    std::string key;  // the key that opened it
    int line;
    unsigned seen = 0;  // matrix fields present: rows, cols, dt, data
    long rows = 0, cols = 0;
  };
  struct Pending {  // "key:" or "-" at the end of a line: a deeper block must follow
    std::string key;
    bool matrix;
    bool map_only;
    size_t indent;
    int line;
  };
  struct Flow {  // an open [ ] or { } (scalars only inside)
    bool map;
    int state;  // seq: 0 after '[', 1 after item, 2 after ','; map: 0 after '{', 2 after ':', 3 after value, 4 after ','
    size_t min_indent;
    int line;
  };

  [[noreturn]] void reject(const std::string& what, const std::string& field = "") const {
    throw InputError(file_, number_, field, what);
  }
  void place(size_t indent, bool item);
  void closeLevel(const Level& level) const;
  void entry(const std::string& text, size_t i, size_t indent);
  void item(const std::string& text, size_t i, size_t indent);
  void matrixField(Level& level, const std::string& name, const std::string& text, size_t i);
  void value(const std::string& text, size_t i, size_t indent);
  void flowTokens(const std::string& text, size_t i);
  std::string scalar(const std::string& text, size_t& i) const;
  std::string key(const std::string& text, size_t& i) const;
  void expectEnd(const std::string& text, size_t i) const;

  std::string file_;
  int number_ = 0;
  bool marker_ = false;
  bool content_ = false;
  std::vector<Level> levels_;
  std::optional<Pending> pending_;
  std::optional<Flow> flow_;
};

void Screen::line(std::string text, int number) {
  number_ = number;
  if (!text.empty() && text.back() == '\r') text.pop_back();  // CRLF
  for (char c : text) {
    if (c == '\t') reject("tab character (indent with spaces)");
    if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) reject("control character in the line");
  }
  const size_t indent = text.find_first_not_of(' ');
  if (flow_) {
    if (indent == npos || text[indent] == '#')
      reject(fmt::format("blank or comment line inside the [ ] or {{ }} opened on line {}", flow_->line));
    if (indent < flow_->min_indent)
      reject(fmt::format("the [ ] or {{ }} opened on line {} must continue on lines indented deeper", flow_->line));
    flowTokens(text, indent);
    return;
  }
  if (indent == npos || text[indent] == '#') return;  // blank line, comment line
  if (text[indent] == '%') {
    if (number != 1 || indent != 0)
      reject("a % directive may only stand at the start of the first line");
    if ((text.compare(0, 9, "%YAML:1.0") != 0 && text.compare(0, 9, "%YAML 1.0") != 0) ||
        text.find_first_not_of(' ', 9) != npos)
      reject("the only directive allowed is %YAML:1.0, alone on the first line");
    return;
  }
  if (text.compare(indent, 3, "---") == 0 || text.compare(indent, 3, "...") == 0) {
    if (indent == 0 && text[0] == '-' && text.find_first_not_of(' ', 3) == npos && !marker_ && !content_) {
      marker_ = true;
      return;
    }
    reject("document marker: only one ---, alone at the start of its line before any key, is allowed");
  }
  const bool is_item = text[indent] == '-' && (indent + 1 == text.size() || text[indent + 1] == ' ');
  place(indent, is_item);
  content_ = true;
  if (is_item)
    item(text, indent, indent);
  else
    entry(text, indent, indent);
}

void Screen::place(size_t indent, bool is_item) {
  if (pending_) {
    if (indent <= pending_->indent)
      throw InputError(file_, pending_->line, pending_->key,
                       "no value (a deeper indented block must follow a bare key or -)");
    if (levels_.size() == kMaxLevels) reject(fmt::format("more than {} levels of nesting", kMaxLevels));
    if (is_item && (pending_->map_only || pending_->matrix)) reject("a sequence item where a map must follow");
    levels_.push_back({indent, is_item, pending_->matrix, pending_->key, pending_->line});
    pending_.reset();
    return;
  }
  if (levels_.empty()) {
    if (is_item || indent != 0) reject("top level must be a map of key: value starting at column 1");
    levels_.push_back({0, false, false, "", number_});
    return;
  }
  while (levels_.back().indent > indent) {
    closeLevel(levels_.back());
    levels_.pop_back();
  }
  if (levels_.back().indent != indent) reject("indentation does not match any enclosing level");
  if (levels_.back().seq != is_item) reject(is_item ? "a sequence item among map keys" : "a map key among sequence items");
}

void Screen::closeLevel(const Level& level) const {
  if (!level.matrix) return;
  if (level.seen != 0xf)
    throw InputError(file_, level.line, level.key, "!!opencv-matrix needs rows, cols, dt and data");
  if (level.rows * level.cols > kMaxMatrixElements)
    throw InputError(file_, level.line, level.key,
                     fmt::format("!!opencv-matrix of {} x {}: more than {} elements", level.rows, level.cols,
                                 kMaxMatrixElements));
}

void Screen::entry(const std::string& text, size_t i, size_t indent) {
  const std::string name = key(text, i);
  Level& level = levels_.back();
  if (level.matrix) return matrixField(level, name, text, i);
  if (i == text.size()) {
    pending_ = Pending{name, false, false, indent, number_};
    return;
  }
  if (text[i] != ' ') reject(fmt::format("expected a space after '{}:'", name));
  i = text.find_first_not_of(' ', i);
  if (i == npos || text[i] == '#') {
    pending_ = Pending{name, false, false, indent, number_};
    return;
  }
  if (text.compare(i, 15, "!!opencv-matrix") == 0) {
    expectEnd(text, i + 15);
    pending_ = Pending{name, true, false, indent, number_};
    return;
  }
  value(text, i, indent);
}

void Screen::item(const std::string& text, size_t i, size_t indent) {
  i = text.find_first_not_of(' ', i + 1);
  if (i == npos || text[i] == '#') {
    pending_ = Pending{levels_.back().key, false, true, indent, number_};
    return;
  }
  if (text[i] == '[') reject("sequences nested in a sequence are not supported");
  value(text, i, indent);
}

void Screen::matrixField(Level& level, const std::string& name, const std::string& text, size_t i) {
  static const char* const kFields[] = {"rows", "cols", "dt", "data"};
  int bit = -1;
  for (int b = 0; b < 4; ++b)
    if (name == kFields[b]) bit = b;
  if (bit < 0) reject("!!opencv-matrix has only rows, cols, dt and data", level.key + "." + name);
  if (level.seen & (1u << bit)) reject("given twice", level.key + "." + name);
  level.seen |= 1u << bit;
  if (i == text.size() || text[i] != ' ') reject("expected a space after ':'", level.key + "." + name);
  i = text.find_first_not_of(' ', i);
  if (i == npos) reject("no value", level.key + "." + name);
  if (bit == 3) {
    if (text[i] != '[') reject("must be a [ ] sequence of numbers", level.key + ".data");
    return value(text, i, levels_.back().indent);
  }
  const size_t start = i;
  const std::string v = scalar(text, i);
  expectEnd(text, i);
  if (bit == 2) {
    const bool ok = (v.size() == 1 && std::string("ucwsifd").find(v[0]) != npos) ||
                    (v.size() == 2 && v[0] >= '1' && v[0] <= '4' && std::string("ucwsifd").find(v[1]) != npos);
    if (!ok) reject(fmt::format("not an OpenCV element type ([1-4]?[ucwsifd]): \"{}\"", v), level.key + ".dt");
    return;
  }
  long n = 0;
  bool ok = !v.empty() && v.size() <= 5;
  for (char c : v) ok = ok && std::isdigit(static_cast<unsigned char>(c));
  if (ok) n = std::stol(v);
  if (!ok || n < 1 || n > kMaxMatrixSide)
    reject(fmt::format("must be an integer in [1, {}], got \"{}\"", kMaxMatrixSide, text.substr(start, i - start)),
           level.key + "." + name);
  (bit == 0 ? level.rows : level.cols) = n;
}

void Screen::value(const std::string& text, size_t i, size_t indent) {
  if (text[i] == '[' || text[i] == '{') {
    flow_ = Flow{text[i] == '{', 0, indent + 1, number_};
    return flowTokens(text, i + 1);
  }
  scalar(text, i);
  expectEnd(text, i);
}

void Screen::flowTokens(const std::string& text, size_t i) {
  Flow& f = *flow_;
  const char close = f.map ? '}' : ']';
  for (i = text.find_first_not_of(' ', i); i != npos; i = text.find_first_not_of(' ', i)) {
    const char c = text[i];
    if (c == '#' && text[i - 1] == ' ') break;  // " # comment" to the end of the line
    if (c == close && (f.state == 0 || f.state == (f.map ? 3 : 1))) {
      flow_.reset();
      return expectEnd(text, i + 1);
    }
    if (c == ',' && f.state == (f.map ? 3 : 1)) {
      f.state = f.map ? 4 : 2;
      ++i;
    } else if (f.map && (f.state == 0 || f.state == 4)) {
      key(text, i);
      if (i == text.size() || text[i] != ' ') reject("a key in { } needs a space and its value after ':'");
      f.state = 2;
    } else if (f.state != (f.map ? 3 : 1)) {
      scalar(text, i);
      f.state = f.map ? 3 : 1;
    } else {
      reject(fmt::format("unexpected '{}' in a {}", shown(c), f.map ? "{ } map" : "[ ] sequence"));
    }
  }
  if (f.map && f.state == 2) reject("a key in { } needs its value on the same line");
}

std::string Screen::scalar(const std::string& text, size_t& i) const {
  if (text[i] == '"') {
    const size_t start = i;
    for (++i; i < text.size() && text[i] != '"'; ++i)
      if (text[i] == '\\' || static_cast<unsigned char>(text[i]) >= 0x7f)
        reject("only printable ASCII without \\ inside a quoted string");
    if (i == text.size()) reject("unterminated quoted string");
    ++i;
    return text.substr(start + 1, i - start - 2);
  }
  const size_t start = i;
  while (i < text.size() && isPlainChar(text[i])) ++i;
  if (i == start) reject(fmt::format("expected a value, got '{}'", shown(text[start])));
  const std::string v = text.substr(start, i - start);
  if (v.find("..") != npos || v.find("--") != npos ||
      ((v[0] == '-' || v[0] == '+') && (v.size() == 1 || !(std::isdigit(static_cast<unsigned char>(v[1])) || v[1] == '.'))))
    reject(fmt::format("not a plain value: \"{}\"", v));
  return v;
}

std::string Screen::key(const std::string& text, size_t& i) const {
  if (!isKeyStart(text[i])) reject(fmt::format("expected a key ([A-Za-z_][A-Za-z0-9_]*:) or '- ', got '{}'", shown(text[i])));
  const size_t start = i;
  while (i < text.size() && isKeyChar(text[i])) ++i;
  if (i == text.size() || text[i] != ':')
    reject(fmt::format("expected ':' after the key \"{}\"", text.substr(start, i - start)));
  ++i;
  return text.substr(start, i - 1 - start);
}

void Screen::expectEnd(const std::string& text, size_t i) const {
  const size_t j = text.find_first_not_of(' ', i);
  if (j == npos || (text[j] == '#' && j > i)) return;  // end of line, or " # comment"
  reject(fmt::format("unexpected '{}' after the value", shown(text[j])));
}

void Screen::finish() {
  if (flow_) throw InputError(file_, flow_->line, "", "[ or { never closed");
  if (pending_)
    throw InputError(file_, pending_->line, pending_->key, "no value (a deeper indented block must follow a bare key or -)");
  for (; !levels_.empty(); levels_.pop_back()) closeLevel(levels_.back());
  if (!content_) throw InputError(file_, 0, "", "no key: value entries");
}

}  // namespace

void screenYaml(std::istream& in, const std::string& file) {
  Screen screen(file);
  std::string text;
  for (int number = 1; std::getline(in, text); ++number) screen.line(text, number);
  screen.finish();
}

}  // namespace omniloc::data::detail
