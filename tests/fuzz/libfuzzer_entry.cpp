// libFuzzer entry point for one target (OMNILOC_FUZZ_TARGET, set per binary by CMake):
// clang++ -fsanitize=fuzzer,address,undefined; run as
//   build/bin/fuzz_encoders tests/fuzz/corpus/encoders -runs=1000000
#include "targets.h"

#include <cstdlib>
#include <filesystem>

namespace {
const omniloc::fuzz::Target& target() {
  static const omniloc::fuzz::Target* t = omniloc::fuzz::findTarget(OMNILOC_FUZZ_TARGET);
  if (!t) std::abort();
  return *t;
}
const std::filesystem::path& scratch() {
  static const std::filesystem::path dir = omniloc::fuzz::makeScratchDir(OMNILOC_FUZZ_TARGET);
  return dir;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  omniloc::fuzz::runOne(target(), scratch(), data, size);
  return 0;
}
