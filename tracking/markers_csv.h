#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <fstream>
#include <limits>
#include <string>
#include <string_view>
#include <vector>

namespace yubi {

// Where a point's position comes from (NatNet's convention: measured, or model filled).
enum class PointSource : uint8_t {
  kMeasured,   // reconstructed from the cameras this frame
  kPredicted,  // the tracker's prediction over a short gap (labelling gap filling)
  kModel,      // filled by the regression model (model/joints.h) while the marker is hidden
};
// "measured" | "predicted" | "model".
const char* PointSourceName(PointSource s);
// False for any other name.
bool ParsePointSource(std::string_view name, PointSource* out);

// One reconstructed point of one frame, in the world frame (mm).
struct MarkerPoint {
  std::string label;                                   // a marker set's label, or "unlabeled"
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  // world, mm
  double residual_mm = std::numeric_limits<double>::quiet_NaN();  // NaN: unknown
  int cameras = 0;      // number of cameras that saw it; 0: unknown
  bool filled = false;  // true: not measured this frame (source is kPredicted or kModel)
  PointSource source = PointSource::kMeasured;
  uint32_t camera_mask = 0;  // bit c: camera c of the rig saw it (not kept in the CSV)
};

struct MarkerFrame {
  int64_t frame = 0;
  int64_t timestamp_ns = 0;
  std::vector<MarkerPoint> points;
};

// Markers CSV (docs/formats.md):
//   frame,timestamp_ns,label,x,y,z[,residual_mm,cameras][,filled][,source]
// One row per point per frame, rows of a frame together, frames in ascending order. x, y, z are
// world millimetres; an empty residual_mm means unknown; filled is 0 or 1; source is measured,
// predicted or model (a file without it: measured, or predicted where filled is 1). Numbers are
// written in their shortest exact form, so a written file reads back bit for bit.
struct MarkersCsvOptions {
  bool quality_columns = true;  // write residual_mm,cameras
  bool filled_column = false;   // write filled
  bool source_column = true;    // write source
};

// Writes frames one by one, so `yubi track` can stream a long session to disk.
class MarkersCsvWriter {
 public:
  // Creates the file and writes the header; throws InputError when it cannot be written.
  explicit MarkersCsvWriter(const std::string& path, const MarkersCsvOptions& options = {});
  void Write(const MarkerFrame& frame);
  // Flushes and closes; throws InputError when writing failed. Called by the destructor too (which
  // swallows the error: call Close() to see it).
  void Close();
  ~MarkersCsvWriter();

 private:
  std::string path_;
  MarkersCsvOptions options_;
  std::ofstream out_;
  bool closed_ = false;
};

void WriteMarkersCsv(const std::string& path, const std::vector<MarkerFrame>& frames,
                     const MarkersCsvOptions& options = {});

// Reads a markers CSV and groups its rows by frame, in file order. Extra, unknown columns are
// ignored (fields may be added to the format). A bad row throws InputError "file:line: problem": a
// field that is not a number, a negative frame or camera count, filled other than 0/1, a source
// other than measured/predicted/model or one that contradicts filled, an empty
// label, a label other than "unlabeled" twice in one frame, one frame with two timestamps, or a
// frame number lower than the one before.
std::vector<MarkerFrame> ReadMarkersCsv(const std::string& path);

}  // namespace yubi
