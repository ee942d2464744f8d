#include "util/file.h"

#include <filesystem>
#include <fstream>
#include <system_error>

#include "util/error.h"

namespace yubi {

void WriteFileAtomically(const std::string& path, const std::string& text) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream f(tmp, std::ios::trunc);
    if (!f) throw InputError(path + ": cannot be written");
    f << text;
    f.flush();
    if (!f) throw InputError(path + ": write failed");
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::filesystem::remove(tmp, ec);
    throw InputError(path + ": cannot be written: " + ec.message());
  }
}

}  // namespace yubi
