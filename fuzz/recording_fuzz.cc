// A recording's text files (capture/recording.cc, RecordingReader): the input holds session.yaml,
// frames.csv, blobs.csv and ground_truth.csv in that order, separated by NUL bytes; a file the
// input does not reach is absent. Videos are not fuzzed here (they are libav's to decode).

#include <cstdint>
#include <filesystem>
#include <string>

#include "capture/recording.h"
#include "fuzz/fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const char* const kFiles[] = {"session.yaml", "frames.csv", "blobs.csv",
                                       "ground_truth.csv"};
  const std::filesystem::path dir = yubi::fuzz::ScratchDir() / "recording";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const auto parts = yubi::fuzz::SplitParts(yubi::fuzz::AsText(data, size), 4);
  for (size_t i = 0; i < parts.size(); ++i) yubi::fuzz::WriteFile(dir / kFiles[i], parts[i]);
  yubi::fuzz::ExpectInputErrorOnly([&] {
    yubi::RecordingReader::Options options;
    options.allow_incomplete = true;
    options.check_videos = false;
    options.on_skip = [](const std::string&) {};  // bad rows are left out, quietly here
    const yubi::RecordingReader r = yubi::RecordingReader::Open(dir.string(), options);
    (void)r.has_video();
    (void)r.video_complete();
    if (r.has_blobs()) (void)r.ReadBlobs();
    if (r.has_truth()) (void)r.ReadTruth();
  });
  return 0;
}
