#include "util/yaml.h"

#include <gtest/gtest.h>

namespace yubi {
namespace {

std::string ErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(YamlNode, NamesFileLineAndKeyOfWrongType) {
  const auto root = YamlNode::LoadString("a: 1\nb:\n  c: abc\n", "x.yaml");
  EXPECT_EQ(root["a"].AsDouble(), 1.0);
  const std::string err = ErrorOf([&] { root["b"]["c"].AsDouble(); });
  EXPECT_EQ(err, "x.yaml:3:6: b.c: expected a number, got 'abc'");
}

TEST(YamlNode, UnknownKeyNamed) {
  const auto root = YamlNode::LoadString("a: 1\nbogus: 2\n", "x.yaml");
  const std::string err = ErrorOf([&] { root.CheckKeys({"a", "b"}); });
  EXPECT_NE(err.find("x.yaml:2:1: bogus: unknown key"), std::string::npos) << err;
}

TEST(YamlNode, MissingKeyNamed) {
  const auto root = YamlNode::LoadString("cams:\n  - name: a\n", "x.yaml");
  const std::string err = ErrorOf([&] { root["cams"][0]["width"]; });
  EXPECT_NE(err.find("cams[0]: missing key 'width'"), std::string::npos) << err;
  EXPECT_NE(err.find("x.yaml:2:"), std::string::npos) << err;
}

TEST(YamlNode, OutOfRangeNamed) {
  const auto root = YamlNode::LoadString("fps: 0\n", "x.yaml");
  const std::string err = ErrorOf([&] { root["fps"].AsDouble(1, 1000); });
  EXPECT_NE(err.find("x.yaml:1:6: fps: value 0 out of range"), std::string::npos) << err;
}

TEST(YamlNode, MissingFileAndBadSyntax) {
  EXPECT_NE(ErrorOf([] { YamlNode::LoadFile("/nonexistent/y.yaml"); }).find("no such file"),
            std::string::npos);
  const std::string err = ErrorOf([] { YamlNode::LoadString("a: [1, 2\n", "bad.yaml"); });
  EXPECT_NE(err.find("bad.yaml:"), std::string::npos) << err;
  EXPECT_NE(err.find("not valid YAML"), std::string::npos) << err;
}

TEST(YamlNode, ListLengthAndNumbers) {
  const auto root = YamlNode::LoadString("v: [1, 2, x]\nw: [1, 2]\n", "x.yaml");
  EXPECT_NE(ErrorOf([&] { root["v"].AsDoubles(3); }).find("v[2]: expected a number"),
            std::string::npos);
  EXPECT_NE(ErrorOf([&] { root["w"].AsDoubles(3); }).find("expected a list of 3 values, got 2"),
            std::string::npos);
  EXPECT_EQ(root["w"].AsDoubles(2), (std::vector<double>{1, 2}));
}

}  // namespace
}  // namespace yubi
