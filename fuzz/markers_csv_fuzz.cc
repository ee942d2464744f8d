// A markers CSV (tracking/markers_csv.cc, ReadMarkersCsv).

#include <cstdint>
#include <filesystem>

#include "fuzz/fuzz_util.h"
#include "tracking/markers_csv.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::filesystem::path path = yubi::fuzz::ScratchDir() / "markers.csv";
  yubi::fuzz::WriteFile(path, yubi::fuzz::AsText(data, size));
  yubi::fuzz::ExpectInputErrorOnly([&] { (void)yubi::ReadMarkersCsv(path.string()); });
  return 0;
}
