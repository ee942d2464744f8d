// Control requests (server/service.cc): the reply the control socket would send to one
// single-frame request, from a service that is not running. Every reply must be a JSON object
// with a boolean "ok". Requests that would record into a folder outside this process's scratch
// folder are left out (a record-start makes the recording it names), the rest run as they are.
// The target works in its scratch folder: give it corpus folders by absolute paths.

#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "fuzz/fuzz_util.h"
#include "server/service.h"

namespace {

// A folder name without separators or dots that could lead out of the current folder.
bool PlainName(const std::string& s) {
  if (s.empty() || s.size() > 32 || s == "." || s == "..") return false;
  for (char c : s)
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '_' && c != '-') return false;
  return true;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const std::filesystem::path dir = [] {
    const std::filesystem::path d = yubi::fuzz::ScratchDir() / "control";
    std::filesystem::create_directories(d);
    std::filesystem::current_path(d);
    return d;
  }();
  const std::string request(yubi::fuzz::AsText(data, size));
  {
    const auto j = nlohmann::json::parse(request, nullptr, false);
    if (j.is_object() && j.contains("dir") &&
        !(j["dir"].is_string() && PlainName(j["dir"].get<std::string>())))
      return -1;  // not added to the corpus
  }
  std::string reply;
  {
    yubi::Service service(yubi::Config{}, yubi::ServiceOptions{});
    reply = service.AnswerControl(request);
  }
  static const bool verbose = std::getenv("YUBI_FUZZ_VERBOSE") != nullptr;
  if (verbose) std::fprintf(stderr, "reply: %s\n", reply.c_str());
  const auto r = nlohmann::json::parse(reply, nullptr, false);
  if (!r.is_object() || !r.contains("ok") || !r["ok"].is_boolean()) std::abort();
  for (const auto& e : std::filesystem::directory_iterator(dir)) std::filesystem::remove_all(e);
  return 0;
}
