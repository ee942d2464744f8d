// A markers CSV (tracking/markers_csv.cc, ReadMarkersCsv) and the frames it holds picked into the
// real-time layout (ToLabelled).

#include <cstdint>
#include <filesystem>

#include "fuzz/fuzz_util.h"
#include "tracking/markers_csv.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::filesystem::path path = yubi::fuzz::ScratchDir() / "markers.csv";
  yubi::fuzz::WriteFile(path, yubi::fuzz::AsText(data, size));
  yubi::fuzz::ExpectInputErrorOnly([&] {
    const auto frames = yubi::ReadMarkersCsv(path.string());
    for (const auto& f : frames) (void)yubi::ToLabelled(f);
  });
  return 0;
}
