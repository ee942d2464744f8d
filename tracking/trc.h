#pragma once

#include <string>

#include "tracking/marker_files.h"

namespace yubi {

// OpenSim's TRC marker file (docs/formats.md): tab-separated, five header lines
//   PathFileType  4  (X/Y/Z)  <file name>
//   DataRate  CameraRate  NumFrames  NumMarkers  Units  OrigDataRate  OrigDataStartFrame
//   OrigNumFrames <their values> Frame#  Time  <label>  <empty>  <empty>  <label> …
//          X1  Y1  Z1  X2 …
// then one row per frame: frame number (1-based), time in seconds, X Y Z of every marker, an
// empty (or NaN) triple where a marker is missing. Units mm, cm or m (converted to mm).

// Reads a TRC file. Throws InputError "file:line: problem" on a missing header line or key, an
// unknown unit, marker names that do not match NumMarkers, a row with too many fields or a field
// that is not a number, or a row count other than NumFrames.
MarkerRecording ReadTrc(const std::string& path);

// Writes `frames` as TRC in mm, one row per frame (Frame# = frame + 1), a column triple per label
// (points of other labels left out and counted). Numbers are written in their shortest exact
// form, so a written file reads back bit for bit. Throws InputError when it cannot be written,
// when a label holds a tab, or when rate <= 0.
MarkerWriteReport WriteTrc(const std::string& path, const std::vector<MarkerFrame>& frames,
                           const std::vector<std::string>& labels, double frame_rate);

}  // namespace yubi
