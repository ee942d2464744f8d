#pragma once

#include <string>

#include "tracking/marker_files.h"

namespace yubi {

// Qualisys Track Manager's TSV export of 3-D markers (docs/formats.md): a header block of
// KEY<TAB>value lines (NO_OF_FRAMES, NO_OF_CAMERAS, NO_OF_MARKERS, FREQUENCY, NO_OF_ANALOG,
// ANALOG_FREQUENCY, DESCRIPTION, TIME_STAMP, DATA_INCLUDED, MARKER_NAMES, TRAJECTORY_TYPES, …),
// then the data: a column line "Frame  Time  <name> X  <name> Y  <name> Z …" and one row per frame
// (older exports: no column line, X Y Z triples only). Millimetres. A missing marker is an empty
// or NaN triple, or 0 0 0 (older exports).

// Reads a TSV export. Throws InputError "file:line: problem" on a missing NO_OF_FRAMES,
// FREQUENCY or MARKER_NAMES, DATA_INCLUDED other than 3D, columns other than Frame, Time and the
// markers' X Y Z in MARKER_NAMES order, a field that is not a number, or counts that disagree.
MarkerRecording ReadQtmTsv(const std::string& path);

}  // namespace yubi
