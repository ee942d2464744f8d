#pragma once

#include <stdexcept>
#include <string>

namespace yubi {

// An error in user input (a config, a rig, a recording, a command-line argument). The message names
// what is wrong and where ("file:line:col: key: problem"). Offline tools throw it; real-time code
// catches it at the edge and reports it.
class InputError : public std::runtime_error {
 public:
  explicit InputError(const std::string& what) : std::runtime_error(what) {}
};

}  // namespace yubi
