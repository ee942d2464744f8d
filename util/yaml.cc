#include "util/yaml.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace yubi {
namespace {

std::string Describe(const YAML::Node& n) {
  if (!n.IsDefined() || n.IsNull()) return "nothing";
  if (n.IsMap()) return "a map";
  if (n.IsSequence()) return "a list";
  return "'" + n.Scalar() + "'";
}

}  // namespace

YamlNode YamlNode::LoadFile(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) throw InputError(path + ": no such file");
  if (std::filesystem::is_directory(path, ec)) throw InputError(path + ": is a folder, not a file");
  std::ifstream in(path);
  if (!in) throw InputError(path + ": cannot be read");
  std::stringstream ss;
  ss << in.rdbuf();
  return LoadString(ss.str(), path);
}

YamlNode YamlNode::LoadString(const std::string& text, const std::string& source) {
  auto file = std::make_shared<const std::string>(source);
  try {
    YAML::Node root = YAML::Load(text);
    YAML::Mark mark = root.IsDefined() ? root.Mark() : YAML::Mark();
    if (mark.line < 0) mark = YAML::Mark();
    return YamlNode(root, file, "", mark);
  } catch (const YAML::Exception& e) {
    std::ostringstream os;
    os << source << ":" << e.mark.line + 1 << ":" << e.mark.column + 1
       << ": not valid YAML: " << e.msg;
    throw InputError(os.str());
  }
}

std::string YamlNode::Where() const {
  std::ostringstream os;
  os << *file_;
  if (mark_.line >= 0) os << ":" << mark_.line + 1 << ":" << mark_.column + 1;
  return os.str();
}

void YamlNode::Fail(const std::string& problem) const {
  std::string msg = Where() + ": ";
  if (!path_.empty()) msg += path_ + ": ";
  throw InputError(msg + problem);
}

std::string YamlNode::Child(std::string_view key) const {
  return path_.empty() ? std::string(key) : path_ + "." + std::string(key);
}

void YamlNode::RequireMap() const {
  if (!node_.IsMap()) Fail("expected a map, got " + Describe(node_));
}

void YamlNode::RequireSequence(size_t n) const {
  if (!node_.IsSequence()) Fail("expected a list, got " + Describe(node_));
  if (n != 0 && node_.size() != n)
    Fail("expected a list of " + std::to_string(n) + " values, got " +
         std::to_string(node_.size()));
}

bool YamlNode::Has(std::string_view key) const {
  if (!node_.IsMap()) return false;
  const YAML::Node child = node_[std::string(key)];
  return child.IsDefined() && !child.IsNull();
}

YamlNode YamlNode::operator[](std::string_view key) const {
  RequireMap();
  const YAML::Node child = node_[std::string(key)];
  if (!child.IsDefined()) {
    YamlNode missing(child, file_, path_, mark_);
    missing.Fail("missing key '" + std::string(key) + "'");
  }
  YAML::Mark m = child.Mark();
  if (m.line < 0) m = mark_;
  return YamlNode(child, file_, Child(key), m);
}

YamlNode YamlNode::operator[](size_t index) const {
  RequireSequence();
  if (index >= node_.size()) Fail("index " + std::to_string(index) + " out of range");
  const YAML::Node child = node_[index];
  YAML::Mark m = child.Mark();
  if (m.line < 0) m = mark_;
  return YamlNode(child, file_, path_ + "[" + std::to_string(index) + "]", m);
}

size_t YamlNode::size() const { return node_.size(); }

void YamlNode::CheckKeys(std::initializer_list<std::string_view> allowed) const {
  RequireMap();
  for (const auto& kv : node_) {
    const std::string key = kv.first.Scalar();
    bool ok = false;
    for (auto a : allowed) ok = ok || a == key;
    if (!ok) {
      std::string list;
      for (auto a : allowed) list += (list.empty() ? "" : ", ") + std::string(a);
      YamlNode bad(kv.first, file_, Child(key), kv.first.Mark());
      bad.Fail("unknown key (expected one of: " + list + ")");
    }
  }
}

std::string YamlNode::AsString() const {
  if (!node_.IsScalar()) Fail("expected a text value, got " + Describe(node_));
  return node_.Scalar();
}

bool YamlNode::AsBool() const {
  if (!node_.IsScalar()) Fail("expected true or false, got " + Describe(node_));
  bool v = false;
  if (!YAML::convert<bool>::decode(node_, v))
    Fail("expected true or false, got " + Describe(node_));
  return v;
}

double YamlNode::AsDouble(double min, double max) const {
  if (!node_.IsScalar()) Fail("expected a number, got " + Describe(node_));
  const std::string& s = node_.Scalar();
  double v = 0;
  size_t used = 0;
  try {
    v = std::stod(s, &used);
  } catch (...) {
    used = 0;
  }
  if (used == 0 || used != s.size()) Fail("expected a number, got " + Describe(node_));
  if (!std::isfinite(v)) Fail("expected a finite number, got " + Describe(node_));
  if (v < min || v > max) {
    std::ostringstream os;
    os << "value " << s << " out of range [" << min << ", " << max << "]";
    Fail(os.str());
  }
  return v;
}

int64_t YamlNode::AsInt(int64_t min, int64_t max) const {
  if (!node_.IsScalar()) Fail("expected a whole number, got " + Describe(node_));
  const std::string& s = node_.Scalar();
  int64_t v = 0;
  size_t used = 0;
  try {
    v = std::stoll(s, &used);
  } catch (...) {
    used = 0;
  }
  if (used == 0 || used != s.size()) Fail("expected a whole number, got " + Describe(node_));
  if (v < min || v > max) {
    std::ostringstream os;
    os << "value " << s << " out of range [" << min << ", " << max << "]";
    Fail(os.str());
  }
  return v;
}

std::vector<double> YamlNode::AsDoubles(size_t n) const {
  RequireSequence(n);
  std::vector<double> out;
  for (size_t i = 0; i < node_.size(); ++i) out.push_back((*this)[i].AsDouble());
  return out;
}

std::string YamlNode::Get(std::string_view key, const std::string& fallback) const {
  return Has(key) ? (*this)[key].AsString() : fallback;
}

double YamlNode::Get(std::string_view key, double fallback, double min, double max) const {
  return Has(key) ? (*this)[key].AsDouble(min, max) : fallback;
}

int64_t YamlNode::GetInt(std::string_view key, int64_t fallback, int64_t min, int64_t max) const {
  return Has(key) ? (*this)[key].AsInt(min, max) : fallback;
}

bool YamlNode::GetBool(std::string_view key, bool fallback) const {
  return Has(key) ? (*this)[key].AsBool() : fallback;
}

std::string YamlNode::Dir() const { return std::filesystem::path(*file_).parent_path().string(); }

std::string YamlNode::ResolvePath(const std::string& p) const {
  std::filesystem::path path(p);
  if (path.is_absolute()) return p;
  const std::string dir = Dir();
  return dir.empty() ? p : (std::filesystem::path(dir) / path).lexically_normal().string();
}

}  // namespace yubi
