#pragma once

#include <yaml-cpp/yaml.h>

#include <initializer_list>
#include <limits>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "util/error.h"

namespace yubi {

// A YAML node that remembers the file it came from and its key path, so that every validation
// failure throws an InputError naming the file, the line, the column and the key:
//   "configs/demo.yaml:12:5: cameras[2].fps: expected a number, got 'abc'".
class YamlNode {
 public:
  // Loads a file; a missing, unreadable or unparsable file throws an InputError naming it.
  static YamlNode LoadFile(const std::string& path);
  // Parses text; `source` names it in messages.
  static YamlNode LoadString(const std::string& text, const std::string& source);

  bool IsMap() const { return node_.IsMap(); }
  bool IsSequence() const { return node_.IsSequence(); }
  bool IsScalar() const { return node_.IsScalar(); }
  bool IsNull() const { return !node_.IsDefined() || node_.IsNull(); }
  bool Has(std::string_view key) const;

  // The value at `key` of a map; throws if the node is not a map or the key is missing.
  YamlNode operator[](std::string_view key) const;
  // The element at `index` of a sequence.
  YamlNode operator[](size_t index) const;
  size_t size() const;
  // Requires a map whose keys are all in `allowed`; names the first unknown key.
  void CheckKeys(std::initializer_list<std::string_view> allowed) const;
  // Requires a map / a sequence (optionally of exactly `n` elements).
  void RequireMap() const;
  void RequireSequence(size_t n = 0) const;

  std::string AsString() const;
  bool AsBool() const;
  double AsDouble(double min = -std::numeric_limits<double>::infinity(),
                  double max = std::numeric_limits<double>::infinity()) const;
  int64_t AsInt(int64_t min = std::numeric_limits<int64_t>::min(),
                int64_t max = std::numeric_limits<int64_t>::max()) const;
  std::vector<double> AsDoubles(size_t n) const;  // a sequence of exactly n finite numbers

  // Optional values with defaults.
  std::string Get(std::string_view key, const std::string& fallback) const;
  double Get(std::string_view key, double fallback, double min = -1e300, double max = 1e300) const;
  int64_t GetInt(std::string_view key, int64_t fallback, int64_t min, int64_t max) const;
  bool GetBool(std::string_view key, bool fallback) const;

  // Where this node is: "file:line:col".
  std::string Where() const;
  const std::string& key_path() const { return path_; }
  const std::string& file() const { return *file_; }
  // The folder of the file, for resolving relative paths inside it.
  std::string Dir() const;
  // Resolves a path written in this file relative to the file's folder.
  std::string ResolvePath(const std::string& p) const;

  [[noreturn]] void Fail(const std::string& problem) const;

  const YAML::Node& raw() const { return node_; }

 private:
  YamlNode(YAML::Node node, std::shared_ptr<const std::string> file, std::string path,
           YAML::Mark mark)
      : node_(std::move(node)), file_(std::move(file)), path_(std::move(path)), mark_(mark) {}
  std::string Child(std::string_view key) const;

  YAML::Node node_;
  std::shared_ptr<const std::string> file_;
  std::string path_;
  YAML::Mark mark_;  // of this node, or of its parent when the node is missing
};

}  // namespace yubi
