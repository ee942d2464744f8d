#pragma once

#include <CLI/CLI.hpp>

#include <functional>
#include <string>
#include <vector>

#include "tracking/recording_observations.h"

namespace yubi::tools {

// Each subcommand registers itself on the `yubi` app: its options and a callback that runs it.
// A callback reports bad input by throwing yubi::InputError (printed as "yubi <cmd>: <message>",
// exit 2) and signals other failures by throwing std::runtime_error (exit 1).
void AddSynthCommand(CLI::App& app);
void AddCalibrateCommand(CLI::App& app);
void AddCalibrateSubjectCommand(CLI::App* calibrate);
void AddCalibrateMaskCommand(CLI::App* calibrate);
void AddDetectCommand(CLI::App& app);

// A recording's frame sets as observations and the rig of its cameras, for track, calibrate
// subject and calibrate mask: tracking/recording_observations.h.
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
void AddNodeCommand(CLI::App& app);

}  // namespace yubi::tools
