#pragma once

// Real captures made by other people with other systems (a chessboard, ChArUco boards on webcams,
// IR camera frames, C3D and TSV files from commercial mocap systems). Tests read them from the
// folder YUBI_REALDATA names at run time, else from the one configured at build time
// (-DYUBI_REALDATA_DIR=...; by default `realdata/` in a `shared/` folder beside the source tree),
// and skip with the reason when a file is absent: they are not part of the repository.
//
//   YUBI_REQUIRE_REAL_DATA(path, "ir_frames/image_15.png");   // skips the test when absent

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <string>

namespace yubi::testing {

inline std::string RealDataDir() {
  if (const char* env = std::getenv("YUBI_REALDATA"); env != nullptr && *env != '\0') return env;
#ifdef YUBI_REALDATA_DIR
  return YUBI_REALDATA_DIR;
#else
  return "";
#endif
}

// The path of `relative` inside the real-data folder, or "" when it is not there.
inline std::string RealDataPath(const std::string& relative) {
  const std::string dir = RealDataDir();
  if (dir.empty()) return "";
  const std::filesystem::path p = std::filesystem::path(dir) / relative;
  std::error_code ec;
  return std::filesystem::exists(p, ec) ? p.string() : "";
}

}  // namespace yubi::testing

#define YUBI_REQUIRE_REAL_DATA(var, relative)                               \
  const std::string var = ::yubi::testing::RealDataPath(relative);          \
  if (var.empty())                                                          \
  GTEST_SKIP() << "real data '" << (relative) << "' is absent (looked in '" \
               << ::yubi::testing::RealDataDir() << "'; set YUBI_REALDATA to its folder)"
