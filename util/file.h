#pragma once

#include <string>

namespace yubi {

// Writes `text` to `path` through a file beside it that is then renamed over `path`, so a failed
// or interrupted write never leaves half a file: `path` holds the old contents or the new ones.
// Throws InputError naming the path.
void WriteFileAtomically(const std::string& path, const std::string& text);

}  // namespace yubi
