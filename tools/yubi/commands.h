#pragma once

#include <CLI/CLI.hpp>

#include <functional>
#include <string>
#include <vector>

#include "calibration/rig.h"
#include "capture/observation.h"
#include "capture/recording.h"
#include "tracking/blob_detector.h"

namespace yubi::tools {

// Each subcommand registers itself on the `yubi` app: its options and a callback that runs it.
// A callback reports bad input by throwing yubi::InputError (printed as "yubi <cmd>: <message>",
// exit 2) and signals other failures by throwing std::runtime_error (exit 1).
void AddSynthCommand(CLI::App& app);
void AddCalibrateCommand(CLI::App& app);
void AddCalibrateSubjectCommand(CLI::App* calibrate);
void AddCalibrateMaskCommand(CLI::App* calibrate);
void AddDetectCommand(CLI::App& app);

// The rig of a recording's cameras: from rig_path, or the recording's own. Throws InputError when
// a camera is missing or has another size.
Rig RigForRecording(const RecordingReader& rec, const std::string& rig_path);
// Every frame set of a recording in order, as 2-D observations: detected on its video (decoded and
// detected in parallel per camera) or on its marker regions, or read from its blobs.csv. nullptr:
// camera missing that frame. A video that lacks frames gives way to the regions, else the blobs.
using FrameSetVisitor = std::function<void(int64_t frame, int64_t timestamp_ns,
                                           const std::vector<const std::vector<Observation>*>&)>;
void ForEachFrameSet(const RecordingReader& rec, const BlobDetectorOptions& detection,
                     bool from_blobs, int threads, const std::string& what,
                     const FrameSetVisitor& visit, bool from_regions = false);
void AddFitCommand(CLI::App& app);
void AddRenderCommand(CLI::App& app);
void AddConvertCommand(CLI::App& app);
void AddMarkersetCommand(CLI::App& app);
void AddLabelCommand(CLI::App& app);
void AddRecordCommand(CLI::App& app);
void AddTrackCommand(CLI::App& app);
void AddEvalCommand(CLI::App& app);
void AddServeCommand(CLI::App& app);
void AddSubCommand(CLI::App& app);
void AddCtlCommand(CLI::App& app);

}  // namespace yubi::tools
