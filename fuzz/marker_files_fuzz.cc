// Marker files of other systems (tracking/marker_files.cc, ReadMarkerRecording): a C3D
// (tracking/c3d_reader.cc, also read cut short as --allow-truncated does), an OpenSim TRC
// (tracking/trc.cc) or a Qualisys QTM TSV export (tracking/qtm_tsv.cc), and what was read written
// back as `yubi convert` writes it (C3D as C3D, TRC and TSV as TRC). One target a format, chosen at
// build time by YUBI_FUZZ_MARKER_KIND, so that each one's corpus stays of its own format.

#include <cstdint>
#include <filesystem>

#include "fuzz/fuzz_util.h"
#include "tracking/marker_files.h"

#if YUBI_FUZZ_MARKER_KIND == 1
#define YUBI_FUZZ_IN "in.c3d"
#define YUBI_FUZZ_OUT "out.c3d"
#elif YUBI_FUZZ_MARKER_KIND == 2
#define YUBI_FUZZ_IN "in.trc"
#define YUBI_FUZZ_OUT "out.trc"
#elif YUBI_FUZZ_MARKER_KIND == 3
#define YUBI_FUZZ_IN "in.tsv"
#define YUBI_FUZZ_OUT "out.trc"
#else
#error "YUBI_FUZZ_MARKER_KIND must be 1 (C3D), 2 (TRC) or 3 (QTM TSV)"
#endif

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::filesystem::path in = yubi::fuzz::ScratchDir() / YUBI_FUZZ_IN;
  const std::filesystem::path out = yubi::fuzz::ScratchDir() / YUBI_FUZZ_OUT;
  yubi::fuzz::WriteFile(in, yubi::fuzz::AsText(data, size));
  yubi::MarkerRecording rec;
  bool read = false;
  yubi::fuzz::ExpectInputErrorOnly([&] {
    rec = yubi::ReadMarkerRecording(in.string());
    read = true;
  });
#if YUBI_FUZZ_MARKER_KIND == 1
  if (!read) {
    yubi::fuzz::ExpectInputErrorOnly([&] {
      yubi::MarkerReadOptions options;
      options.allow_truncated = true;
      rec = yubi::ReadMarkerRecording(in.string(), options);
      read = true;
    });
  }
#endif
  if (read) {
    yubi::fuzz::ExpectInputErrorOnly([&] { (void)yubi::WriteMarkerRecording(out.string(), rec); });
  }
  return 0;
}
