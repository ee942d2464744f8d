#include "tools/yubi/commands.h"
namespace yubi::tools {
void AddFitCommand(CLI::App&) {}
void AddRenderCommand(CLI::App&) {}
}  // namespace yubi::tools
