#pragma once

// Helpers shared by the libFuzzer targets: a private scratch folder for parsers that read files,
// and the rule every target checks — bad input is an InputError, nothing else may escape.

#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>
#include <vector>

#include "util/error.h"

namespace yubi::fuzz {

// A folder of this process's own under the system's temporary folder, removed at exit.
inline const std::filesystem::path& ScratchDir() {
  static const std::filesystem::path dir = [] {
    std::string tmpl = (std::filesystem::temp_directory_path() / "yubi-fuzz-XXXXXX").string();
    if (mkdtemp(tmpl.data()) == nullptr) std::abort();
    std::filesystem::path p(tmpl);
    static const std::filesystem::path to_remove = p;
    std::atexit([] {
      std::error_code ec;
      std::filesystem::remove_all(to_remove, ec);
    });
    return p;
  }();
  return dir;
}

inline void WriteFile(const std::filesystem::path& path, std::string_view bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  if (!out) std::abort();
}

inline std::string_view AsText(const uint8_t* data, size_t size) {
  return {reinterpret_cast<const char*>(data), size};
}

// Splits an input into up to `n` parts at NUL bytes (several files from one input).
inline std::vector<std::string_view> SplitParts(std::string_view text, size_t n) {
  std::vector<std::string_view> parts;
  while (parts.size() + 1 < n) {
    const size_t nul = text.find('\0');
    if (nul == std::string_view::npos) break;
    parts.push_back(text.substr(0, nul));
    text.remove_prefix(nul + 1);
  }
  parts.push_back(text);
  return parts;
}

// Runs a parse: an InputError is the expected answer to bad input and must name a place (a
// non-empty message); any other exception escapes, and libFuzzer reports it as a crash.
template <typename F>
void ExpectInputErrorOnly(F&& parse) {
  try {
    parse();
  } catch (const InputError& e) {
    if (std::string_view(e.what()).empty()) std::abort();
    // To see why a seed is refused: YUBI_FUZZ_VERBOSE=1 fuzz_x -runs=0 corpus/x
    static const bool verbose = std::getenv("YUBI_FUZZ_VERBOSE") != nullptr;
    if (verbose) std::fprintf(stderr, "InputError: %s\n", e.what());
  }
}

}  // namespace yubi::fuzz
