// yubi: real-time optical marker motion capture for the hand. One binary, one subcommand per job.
#include <cstdio>
#include <exception>

#include "tools/yubi/commands.h"
#include "util/error.h"

int main(int argc, char** argv) {
  CLI::App app{"yubi: real-time optical marker motion capture for the hand"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "yubi 0.1.0");
  yubi::tools::AddServeCommand(app);
  yubi::tools::AddSubCommand(app);
  yubi::tools::AddCtlCommand(app);
  yubi::tools::AddNodeCommand(app);
  yubi::tools::AddSynthCommand(app);
  yubi::tools::AddCalibrateCommand(app);
  yubi::tools::AddDetectCommand(app);
  yubi::tools::AddRecordCommand(app);
  yubi::tools::AddTrackCommand(app);
  yubi::tools::AddEvalCommand(app);
  yubi::tools::AddFitCommand(app);
  yubi::tools::AddRenderCommand(app);
  yubi::tools::AddConvertCommand(app);
  yubi::tools::AddMarkersetCommand(app);
  yubi::tools::AddLabelCommand(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const yubi::InputError& e) {
    std::fprintf(stderr, "yubi: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "yubi: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
