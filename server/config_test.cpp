#include "server/config.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

namespace fs = std::filesystem;

namespace yubi {
namespace {

const std::string kConfigs = std::string(YUBI_SOURCE_DIR) + "/configs";

std::string LoadError(const std::string& text) {
  const fs::path p = fs::path(kConfigs) / ("test_config_" + std::to_string(getpid()) + ".yaml");
  std::ofstream(p) << text;
  std::string err;
  try {
    Config::Load(p.string());
  } catch (const InputError& e) {
    err = e.what();
  }
  fs::remove(p);
  return err;
}

TEST(Config, DemoConfigLoads) {
  const Config c = Config::Load(kConfigs + "/demo.yaml");
  EXPECT_EQ(c.cameras.size(), 6u);
  EXPECT_EQ(c.rig.cameras.size(), 6u);
  EXPECT_EQ(c.fps, 120);
  EXPECT_EQ(c.marker_set_name, "two_finger");
  EXPECT_EQ(c.synthetic.motion.kind, MotionKind::kFree);
  EXPECT_EQ(c.synthetic.render.static_strays_per_camera, 2);
  EXPECT_EQ(c.synthetic.motion.moving_strays, 1);
  EXPECT_EQ(c.synthetic.motion.hand.index_proximal, 40.0);
}

TEST(Config, ErrorsNameFileLineAndKey) {
  EXPECT_NE(LoadError("rig: demo_rig.yaml\nfps: fast\n").find(":2:6: fps: expected a number"),
            std::string::npos);
  EXPECT_NE(LoadError("rig: demo_rig.yaml\nfsp: 100\n").find(":2:1: fsp: unknown key"),
            std::string::npos);
  EXPECT_NE(LoadError("rig: nowhere.yaml\n").find("rig: cannot load the rig"), std::string::npos);
  EXPECT_NE(LoadError("rig: demo_rig.yaml\nfps: 0\n").find("fps: value 0 out of range"),
            std::string::npos);
  EXPECT_NE(LoadError("rig: demo_rig.yaml\nsynthetic: {motion: dance}\n")
                .find("synthetic.motion: unknown motion 'dance'"),
            std::string::npos);
  EXPECT_NE(LoadError("rig: demo_rig.yaml\ncameras: [{name: cam0}, {name: cam0}]\n")
                .find("configured twice"),
            std::string::npos);
  EXPECT_NE(LoadError("rig: demo_rig.yaml\ncameras: [{name: cam9}]\n").find("no camera 'cam9'"),
            std::string::npos);
  EXPECT_NE(LoadError("rig: demo_rig.yaml\nsynthetic: {render: {noise_sigma: -1}}\n")
                .find("synthetic.render.noise_sigma: value -1 out of range"),
            std::string::npos);
  EXPECT_NE(LoadError("rig: demo_rig.yaml\nsynthetic: {wand: {positions_mm: [0, 100, 200]}}\n")
                .find("unequal"),
            std::string::npos);
  EXPECT_NE(LoadError("rig: [unclosed\n").find("not valid YAML"), std::string::npos);
}

}  // namespace
}  // namespace yubi
