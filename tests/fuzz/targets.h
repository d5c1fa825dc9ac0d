#pragma once
// Fuzz entry points, one per input parser (issue 10). Each writes the input bytes to a file
// in `scratch` (the readers take paths, so the whole public read path is exercised), reads
// it, and checks that the reader either returns a value meeting its documented invariants
// or throws data::InputError naming that file. Anything else aborts: a crash, another
// exception type, an invariant broken in a parsed value (NaN, time not increasing, ...).
// Built into the seeded mutation driver (fuzz_main.cpp, g++) and, with OMNILOC_LIBFUZZER,
// into one libFuzzer binary per target (libfuzzer_entry.cpp, clang -fsanitize=fuzzer).

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string_view>
#include <vector>

namespace omniloc::fuzz {

enum class Outcome { kParsed, kRejected };  // the only two acceptable outcomes

struct Target {
  const char* name;       // also the corpus folder tests/fuzz/corpus/<name>/
  const char* file_name;  // the file the bytes are written to (readers key on extensions)
  Outcome (*run)(const std::filesystem::path& file);
};

const std::vector<Target>& targets();
const Target* findTarget(std::string_view name);

// Writes the bytes to scratch/target.file_name and runs the target; aborts on a bug.
Outcome runOne(const Target& target, const std::filesystem::path& scratch, const uint8_t* data, size_t size);

// A scratch folder for the files under test: /dev/shm when writable, else the temp dir.
std::filesystem::path makeScratchDir(std::string_view tag);

}  // namespace omniloc::fuzz
