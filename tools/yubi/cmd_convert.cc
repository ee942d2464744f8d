// yubi convert: a marker file from one format to another (yubi's markers CSV, C3D, TRC, QTM TSV
// in; CSV, C3D, TRC out), so captures from other systems come in and yubi's go out.
#include <cstdio>
#include <memory>
#include <string>

#include "tools/yubi/commands.h"
#include "tracking/marker_files.h"
#include "util/error.h"

namespace yubi::tools {
namespace {

struct ConvertArgs {
  std::string in, out;
  double rate = 0;
  bool allow_truncated = false;
};

void RunConvert(const ConvertArgs& a) {
  MarkerReadOptions ro;
  ro.allow_truncated = a.allow_truncated;
  MarkerRecording rec = ReadMarkerRecording(a.in, ro);
  size_t points = 0;
  for (const MarkerFrame& f : rec.frames) points += f.points.size();
  std::printf("read %s (%s): %zu frames, %zu points", a.in.c_str(), rec.format.c_str(),
              rec.frames.size(), points);
  if (!rec.labels.empty()) std::printf(", %zu trajectories", rec.labels.size());
  if (rec.frame_rate > 0) std::printf(", %g Hz", rec.frame_rate);
  std::printf("\n");
  if (a.rate > 0) rec.frame_rate = a.rate;
  const MarkerWriteReport w = WriteMarkerRecording(a.out, rec);
  std::printf("wrote %s: %lld frames", a.out.c_str(), static_cast<long long>(w.frames));
  if (!w.labels.empty()) std::printf(", %zu trajectories", w.labels.size());
  if (w.frame_rate > 0) std::printf(", %g Hz", w.frame_rate);
  if (w.points_left_out > 0)
    std::printf(", %lld points left out (unlabelled, or a label's second point in a frame)",
                static_cast<long long>(w.points_left_out));
  std::printf("\n");
}

}  // namespace

void AddConvertCommand(CLI::App& app) {
  auto args = std::make_shared<ConvertArgs>();
  CLI::App* cmd = app.add_subcommand(
      "convert",
      "Convert a marker file by its extension: .csv (yubi), .c3d, .trc (OpenSim) or .tsv (Qualisys "
      "QTM, read only) in; .csv, .c3d or .trc out");
  cmd->add_option("IN", args->in, "Marker file to read")->required()->check(CLI::ExistingFile);
  cmd->add_option("OUT", args->out, "Marker file to write")->required();
  cmd->add_option("--rate", args->rate,
                  "Frame rate (Hz) to write; default: the input's, or its timestamps'")
      ->check(CLI::Range(1e-3, 1e6));
  cmd->add_flag("--allow-truncated", args->allow_truncated,
                "Read the whole frames of a C3D whose data was cut short");
  cmd->callback([args] { RunConvert(*args); });
}

}  // namespace yubi::tools
