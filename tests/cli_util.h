#pragma once

#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <string>

namespace yubi::testing {

struct CommandResult {
  int exit_code = -1;
  std::string output;  // stdout and stderr
};

// Runs a shell command line and captures its output and exit code.
inline CommandResult RunCommand(const std::string& command) {
  CommandResult r;
  FILE* p = popen((command + " 2>&1").c_str(), "r");
  if (p == nullptr) return r;
  std::array<char, 4096> buf;
  size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) r.output.append(buf.data(), n);
  const int status = pclose(p);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

inline std::string Yubi() { return std::string(YUBI_BIN_DIR) + "/yubi"; }
inline std::string Configs() { return std::string(YUBI_SOURCE_DIR) + "/configs"; }

}  // namespace yubi::testing
