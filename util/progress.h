#pragma once

#include <cstdint>
#include <string>

namespace yubi {

// A one-line progress display on a terminal (stderr); silent when stderr is not a terminal.
class Progress {
 public:
  Progress(std::string what, int64_t total);
  ~Progress();
  void Update(int64_t done);
  void Finish();

 private:
  std::string what_;
  int64_t total_;
  bool tty_;
  int last_percent_ = -1;
  bool finished_ = false;
};

}  // namespace yubi
