#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "tracking/markers_csv.h"

namespace yubi {

// C3D export of labelled 3-D trajectories (docs/formats.md), for the biomechanics tools Vicon and
// OptiTrack users already have (Mokka, ezc3d, btk, Visual3D). The file follows the C3D User Guide
// (c3d.org): Intel byte order, floating-point storage (negative POINT:SCALE), 512-byte blocks, a
// header block, the parameter section from block 2, then the 3-D data; no analog data.
//
// Frame counts above 65535 do not fit the 16-bit header words and POINT:FRAMES, so the header and
// POINT:FRAMES then hold 65535 and the count is in TRIAL:ACTUAL_START_FIELD / ACTUAL_END_FIELD
// (Vicon's 32-bit convention, always written) and in POINT:LONG_FRAMES, as the guide recommends
// for readers of either convention.

// Labels and descriptions are stored as fixed-width character arrays of this many characters,
// the width most tools write and expect.
inline constexpr int kC3dLabelWidth = 32;

struct C3dPoint {
  Eigen::Vector3f pos = Eigen::Vector3f::Zero();  // world, mm
  // Mean reprojection residual of the reconstruction, mm. C3D gives it one byte in units of
  // |POINT:SCALE|; 0 means "not measured" (interpolated / filtered) there, so a measured point
  // with a tiny residual is stored as the smallest non-zero value.
  float residual_mm = 0;
  // Bit i: camera i + 1 contributed. C3D has only 7 camera bits (the 8th would be the sign bit
  // that marks an invalid point), so bit 7 is dropped: cameras beyond the 7th are not recorded.
  uint8_t camera_mask = 0;
  bool valid = false;  // false: missing in this frame, stored as the spec's invalid point
};

struct C3dWriteOptions {
  double frame_rate = 0;                  // Hz, > 0
  std::vector<std::string> labels;        // POINT:LABELS, one per point: a marker set's
  std::vector<std::string> descriptions;  // POINT:DESCRIPTIONS: empty, or one per label
  std::string version_label;              // MANUFACTURER:VERSION_LABEL; empty: this build's version
};

// Writes `frames` ([frame][label], in the order of options.labels) to a C3D file at `path`.
// Labels are 1 to kC3dLabelWidth printable ASCII characters without spaces, and unique;
// descriptions at most kC3dLabelWidth bytes. Invalid points are written as the spec's missing
// point (residual word -1, coordinates 0). POINT:SCALE is computed from the data as the guide
// asks (largest coordinate / 32000, widened so that the largest residual fits its byte).
// Throws InputError naming the file on inconsistent input (no labels, a bad or duplicate label,
// a frame with the wrong number of points, a non-finite value, a negative residual, rate <= 0) —
// checked before the file is touched — or when the file cannot be written (a partial file is
// removed).
void WriteC3d(const std::string& path, const C3dWriteOptions& options,
              const std::vector<std::vector<C3dPoint>>& frames);

// One frame's points as C3D points, one per label of `labels` in that order: a measured point with
// its residual (a measured point of unknown residual still gets a non-zero one), a filled point
// (the model's or the tracker's, source model or predicted) valid with residual 0 — the C3D
// convention for a point that was not measured —, an absent label the spec's invalid point.
// Other labels are left out; of a label's points a measured one wins, else the first.
std::vector<C3dPoint> MarkerPointsForC3d(const MarkerFrame& frame,
                                         const std::vector<std::string>& labels);

}  // namespace yubi
