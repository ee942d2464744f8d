// A session config (server/config.cc, Config::Load) read from a file beside a copy of the
// project's configs/ folder (linked), so that the rig, marker set, model and subject it names are
// found and loaded as they would be.

#include <cstdint>
#include <filesystem>

#include "fuzz/fuzz_util.h"
#include "server/config.h"

namespace {

std::filesystem::path ConfigDir() {
  static const std::filesystem::path dir = [] {
    const std::filesystem::path d = yubi::fuzz::ScratchDir() / "configs";
    std::filesystem::create_directories(d);
    for (const auto& e : std::filesystem::directory_iterator(YUBI_SOURCE_DIR "/configs"))
      std::filesystem::create_symlink(e.path(), d / e.path().filename());
    return d;
  }();
  return dir;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::filesystem::path path = ConfigDir() / "fuzz_config.yaml";
  yubi::fuzz::WriteFile(path, yubi::fuzz::AsText(data, size));
  yubi::fuzz::ExpectInputErrorOnly([&] {
    const yubi::Config c = yubi::Config::Load(path.string());
    (void)c.CameraRig();
  });
  return 0;
}
