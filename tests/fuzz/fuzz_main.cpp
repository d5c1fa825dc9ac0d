// Seeded mutation fuzzer for the input parsers (targets.h), built with g++ (no libFuzzer).
//   omniloc_fuzz TARGET --corpus DIR [--runs N] [--seed S] [--max-seconds T]
//   omniloc_fuzz TARGET --reproduce FILE
// Each input is a corpus file with 1-4 mutations: bit flips, random bytes, byte inserts and
// deletes, chunk duplication, splices with another corpus file, interesting tokens (NaN,
// inf, huge and denormal numbers, int64 limits, separators, YAML syntax), a number replaced
// by one of those, truncation, LF -> CRLF, or the empty input. A bug aborts (targets.cpp);
// the input that caused it stays in the scratch folder as `last-input`. A watchdog aborts on an input that takes longer than 10 s (hang).

#include "targets.h"

#include <algorithm>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <random>
#include <string>
#include <vector>

#include <unistd.h>

namespace {

namespace fs = std::filesystem;
using Bytes = std::string;

const char* const kTokens[] = {
    "nan", "NaN", "-nan", "inf", "-inf", "Infinity", ".inf", ".nan", "1e309", "-1e309", "1e308", "4.9e-324",
    "1e-320", "2.2250738585072014e-308", "0", "-0", "-0.0", "1", "-1", "3", "4", "65535", "65536", "2147483647",
    "2147483648", "-2147483649", "9223372036854775807", "9223372036854775808", "-9223372036854775808",
    "-9223372036854775809", "18446744073709551616", "1e18", "0x10", "1e", "+", "-", ".", "e5", "", ",", ",,",
    " ", "\t", "\n", "\r\n", "\r", "#", "\"", "'", "%YAML:1.0\n", "---\n", "!!opencv-matrix", "rows: 3", "cols: 2",
    "dt: d", "dt: f", "dt: u", "data: [", "[", "]", "{", "}", ":", ": ", "- ", "- {", "*a", "&a ", "<<: ",
    "t,enc1,enc2,enc3,enc4\n", "frame,t\n", "\x00", "\xff", "\xef\xbb\xbf"};

bool isNumberChar(char c) { return (c >= '0' && c <= '9') || c == '.' || c == '-' || c == '+' || c == 'e'; }

class Mutator {
 public:
  Mutator(const std::vector<Bytes>& corpus, uint64_t seed) : corpus_(corpus), rng_(seed) {}

  Bytes next() {
    Bytes b = corpus_[pick(corpus_.size())];
    if (pick(64) == 0) return {};  // the empty input
    const size_t n = 1 + pick(4);
    for (size_t k = 0; k < n; ++k) mutate(b);
    return b;
  }

 private:
  size_t pick(size_t n) { return n == 0 ? 0 : std::uniform_int_distribution<size_t>(0, n - 1)(rng_); }
  const char* token() { return kTokens[pick(std::size(kTokens))]; }

  void mutate(Bytes& b) {
    switch (pick(11)) {
      case 0:  // bit flip
        if (!b.empty()) b[pick(b.size())] ^= static_cast<char>(1u << pick(8));
        break;
      case 1:  // random byte
        if (!b.empty()) b[pick(b.size())] = static_cast<char>(pick(256));
        break;
      case 2:  // insert random bytes
        b.insert(pick(b.size() + 1), std::string(1 + pick(4), static_cast<char>(pick(256))));
        break;
      case 3:  // delete a range
        if (!b.empty()) {
          const size_t at = pick(b.size());
          b.erase(at, 1 + pick(std::min<size_t>(16, b.size() - at)));
        }
        break;
      case 4:  // duplicate a chunk (repeated lines, timestamps)
        if (!b.empty()) {
          const size_t at = pick(b.size()), len = 1 + pick(std::min<size_t>(64, b.size() - at));
          b.insert(pick(b.size() + 1), b.substr(at, len));
        }
        break;
      case 5: {  // splice with another corpus file
        const Bytes& o = corpus_[pick(corpus_.size())];
        b = b.substr(0, pick(b.size() + 1)) + o.substr(pick(o.size() + 1));
        break;
      }
      case 6:  // insert a token
        b.insert(pick(b.size() + 1), token());
        break;
      case 7:
      case 8: {  // replace a number by a token
        if (b.empty()) break;
        size_t at = pick(b.size());
        while (at < b.size() && !isNumberChar(b[at])) ++at;
        if (at == b.size()) break;
        size_t end = at;
        while (end < b.size() && isNumberChar(b[end])) ++end;
        while (at > 0 && isNumberChar(b[at - 1])) --at;
        b.replace(at, end - at, token());
        break;
      }
      case 9:  // truncate
        b.resize(pick(b.size() + 1));
        break;
      case 10: {  // LF -> CRLF
        Bytes out;
        for (char c : b) {
          if (c == '\n') out += '\r';
          out += c;
        }
        b = out;
        break;
      }
    }
  }

  const std::vector<Bytes>& corpus_;
  std::mt19937_64 rng_;
};

Bytes readFile(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return Bytes(std::istreambuf_iterator<char>(in), {});
}

const omniloc::fuzz::Target* g_target = nullptr;
char g_input_path[4096];

void onAlarm(int) {
  const char msg[] = "FUZZ BUG: hang (input took > 10 s): ";
  (void)!write(2, msg, sizeof msg - 1);
  (void)!write(2, g_input_path, std::strlen(g_input_path));
  (void)!write(2, "\n", 1);
  _exit(3);
}

int usage() {
  std::fprintf(stderr, "usage: omniloc_fuzz TARGET --corpus DIR [--runs N] [--seed S] [--max-seconds T]\n"
                       "       omniloc_fuzz TARGET --reproduce FILE\ntargets:");
  for (const auto& t : omniloc::fuzz::targets()) std::fprintf(stderr, " %s", t.name);
  std::fprintf(stderr, "\n");
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) return usage();
  const omniloc::fuzz::Target* target = omniloc::fuzz::findTarget(argv[1]);
  if (!target) return usage();
  g_target = target;
  fs::path corpus_dir, reproduce;
  uint64_t runs = 10000, seed = 1;
  double max_seconds = 0;
  for (int i = 2; i + 1 < argc; i += 2) {
    const std::string key = argv[i], value = argv[i + 1];
    if (key == "--corpus") corpus_dir = value;
    else if (key == "--reproduce") reproduce = value;
    else if (key == "--runs") runs = std::stoull(value);
    else if (key == "--seed") seed = std::stoull(value);
    else if (key == "--max-seconds") max_seconds = std::stod(value);
    else return usage();
  }
  const fs::path scratch = omniloc::fuzz::makeScratchDir(target->name);
  std::snprintf(g_input_path, sizeof g_input_path, "%s", (scratch / target->file_name).c_str());
  std::signal(SIGALRM, onAlarm);

  if (!reproduce.empty()) {
    const Bytes b = readFile(reproduce);
    const auto outcome = omniloc::fuzz::runOne(*target, scratch, reinterpret_cast<const uint8_t*>(b.data()), b.size());
    std::printf("%s: %s\n", reproduce.c_str(), outcome == omniloc::fuzz::Outcome::kParsed ? "parsed" : "rejected");
    fs::remove_all(scratch);
    return 0;
  }
  std::vector<Bytes> corpus;
  if (fs::is_directory(corpus_dir))
    for (const auto& e : fs::directory_iterator(corpus_dir))
      if (e.is_regular_file()) corpus.push_back(readFile(e.path()));
  if (corpus.empty()) {
    std::fprintf(stderr, "omniloc_fuzz: no corpus files in %s\n", corpus_dir.c_str());
    return 2;
  }
  std::sort(corpus.begin(), corpus.end());  // directory order is not fixed; the seed's stream is

  Mutator mutator(corpus, seed);
  uint64_t parsed = 0, rejected = 0, done = 0;
  const auto start = std::chrono::steady_clock::now();
  auto elapsed = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(); };
  // The raw input, kept when the process dies (abort, sanitizer report, hang).
  const fs::path last_input = scratch / "last-input";
  std::fprintf(stderr, "%s: a crash leaves its input in %s (replay with --reproduce)\n", target->name,
               last_input.c_str());
  for (; done < runs; ++done) {
    // Every input: the corpus itself first (must be handled), then mutations.
    const Bytes b = done < corpus.size() ? corpus[done] : mutator.next();
    if (std::FILE* f = std::fopen(last_input.c_str(), "wb")) {
      std::fwrite(b.data(), 1, b.size(), f);
      std::fclose(f);
    }
    alarm(10);
    const auto outcome = omniloc::fuzz::runOne(*target, scratch, reinterpret_cast<const uint8_t*>(b.data()), b.size());
    alarm(0);
    (outcome == omniloc::fuzz::Outcome::kParsed ? parsed : rejected)++;
    if (max_seconds > 0 && (done & 255) == 0 && elapsed() > max_seconds) {
      ++done;
      break;
    }
  }
  const double s = elapsed();
  std::error_code ec;
  fs::remove_all(scratch, ec);
  std::printf("%s: %llu inputs (%llu parsed, %llu rejected with InputError) in %.1f s, %.0f inputs/s, seed %llu: no bug\n",
              target->name, static_cast<unsigned long long>(done), static_cast<unsigned long long>(parsed),
              static_cast<unsigned long long>(rejected), s, static_cast<double>(done) / s,
              static_cast<unsigned long long>(seed));
  return 0;
}
