// docs/figures.md against the README (issue 19): every decimal figure the README states has a
// row, and every test the table names exists.
#include <algorithm>
#include <cctype>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace omniloc {
namespace {

namespace fs = std::filesystem;

std::string slurp(const fs::path& p) {
  std::ifstream in(p);
  EXPECT_TRUE(in) << p;
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::vector<std::string> lines(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  for (std::string l; std::getline(in, l);) out.push_back(l);
  return out;
}

// Decimal numbers ("0.140", "1.5e-14") of a text, without their sign; code spans (`...`) left out.
std::vector<std::string> decimals(const std::string& text) {
  std::string t;
  bool code = false;
  for (char c : text) {
    if (c == '`') code = !code;
    else if (!code) t += c;
  }
  std::vector<std::string> out;
  const auto digit = [&](size_t i) { return i < t.size() && std::isdigit(static_cast<unsigned char>(t[i])); };
  for (size_t i = 0; i < t.size(); ++i) {
    if (!digit(i) || (i > 0 && (std::isalnum(static_cast<unsigned char>(t[i - 1])) || t[i - 1] == '.' || t[i - 1] == '_')))
      continue;
    size_t j = i;
    while (digit(j)) ++j;
    if (j >= t.size() || t[j] != '.' || !digit(j + 1)) {
      i = j;
      continue;
    }
    ++j;
    while (digit(j)) ++j;
    if (j + 1 < t.size() && t[j] == 'e' && (digit(j + 1) || (t[j + 1] == '-' && digit(j + 2)))) {
      j += t[j + 1] == '-' ? 2 : 1;
      while (digit(j)) ++j;
    }
    out.push_back(t.substr(i, j - i));
    i = j;
  }
  return out;
}

// The README's prose and tables: command blocks (indented 4 spaces, or fenced) left out.
std::vector<std::string> readmeFigures(const std::string& readme) {
  std::vector<std::string> out;
  bool fenced = false;
  for (const std::string& l : lines(readme)) {
    if (l.rfind("```", 0) == 0) fenced = !fenced;
    if (fenced || l.rfind("    ", 0) == 0) continue;
    for (std::string& d : decimals(l)) out.push_back(std::move(d));
  }
  return out;
}

std::vector<std::vector<std::string>> tableRows(const std::string& md) {
  std::vector<std::vector<std::string>> rows;
  for (const std::string& l : lines(md)) {
    if (l.empty() || l[0] != '|' || l.rfind("|---", 0) == 0) continue;
    std::vector<std::string> cells;
    std::string cell;
    for (size_t i = 1; i < l.size(); ++i) {
      if (l[i] == '|') cells.push_back(cell), cell.clear();
      else cell += l[i];
    }
    rows.push_back(cells);
  }
  if (!rows.empty()) rows.erase(rows.begin());  // header
  return rows;
}

TEST(Docs, DecimalExtractionSkipsCodeSpansAndKeepsExponents) {
  EXPECT_EQ(decimals("ATE 0.140 mm, `--delta 1.0` then 1.5e-14 m (4.0x), -0.025 %, v3.2 and 640x480, 37.38 ms."),
            (std::vector<std::string>{"0.140", "1.5e-14", "4.0", "0.025", "37.38"}));
  EXPECT_EQ(readmeFigures("prose 2.5\n    build/bin/omniloc --x 9.5\n```\n7.5\n```\n| a | 0.301 |\n"),
            (std::vector<std::string>{"2.5", "0.301"}));
}

TEST(Docs, EveryReadmeFigureHasARow) {
  const fs::path src(OMNILOC_SOURCE_DIR);
  const std::vector<std::vector<std::string>> rows = tableRows(slurp(src / "docs/figures.md"));
  ASSERT_GT(rows.size(), 20u);
  std::multiset<std::string> listed;
  for (const auto& r : rows) {
    ASSERT_EQ(r.size(), 3u) << r.front();
    for (const std::string& d : decimals(r[0])) listed.insert(d);
  }
  const std::vector<std::string> figures = readmeFigures(slurp(src / "README.md"));
  EXPECT_GT(figures.size(), 150u);
  for (const std::string& f : figures)
    EXPECT_TRUE(listed.count(f)) << "README states " << f << " but docs/figures.md has no row listing it";

  // Every test the table names exists (Suite.Name, or Suite.Prefix* / Suite.*).
  const auto word = [](char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_'; };
  std::set<std::string> tests;
  for (const fs::directory_entry& e : fs::recursive_directory_iterator(src / "tests")) {
    if (e.path().extension() != ".cpp") continue;
    const std::string text = slurp(e.path());
    for (size_t p = text.find("TEST"); p != std::string::npos; p = text.find("TEST", p + 4)) {
      size_t q = p + 4;
      if (text.compare(q, 2, "_F") == 0) q += 2;
      if (q >= text.size() || text[q] != '(') continue;
      const size_t comma = text.find(", ", q), close = text.find(')', q);
      if (comma == std::string::npos || close == std::string::npos || comma > close) continue;
      tests.insert(text.substr(q + 1, comma - q - 1) + "." + text.substr(comma + 2, close - comma - 2));
    }
  }
  size_t checked = 0;
  for (const auto& r : rows) {
    const std::string& cell = r[2];
    for (size_t open = cell.find('`'); open != std::string::npos; open = cell.find('`', open + 1)) {
      const size_t close = cell.find('`', open + 1);
      if (close == std::string::npos) break;
      std::string name = cell.substr(open + 1, close - open - 1);
      open = close;
      const size_t dot = name.find('.');
      if (dot == std::string::npos || dot == 0 || !std::isupper(static_cast<unsigned char>(name[0])) ||
          !std::all_of(name.begin(), name.begin() + static_cast<std::ptrdiff_t>(dot), word))
        continue;
      const std::string tail = name.substr(dot + 1);
      const bool prefix = !tail.empty() && tail.back() == '*';
      const std::string body = prefix ? tail.substr(0, tail.size() - 1) : tail;
      if (!std::all_of(body.begin(), body.end(), word) || (!prefix && (body.empty() || !std::isupper(static_cast<unsigned char>(body[0])))))
        continue;
      if (prefix) name.pop_back();
      const bool found = prefix ? std::any_of(tests.begin(), tests.end(), [&](const std::string& t) { return t.rfind(name, 0) == 0; })
                                : tests.count(name) > 0;
      EXPECT_TRUE(found) << "docs/figures.md names `" << cell.substr(0, 0) << name << (prefix ? "*" : "")
                         << "`, which no test defines";
      ++checked;
    }
  }
  EXPECT_GT(checked, 25u);
}

}  // namespace
}  // namespace omniloc
