#include "calibration/rig.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

namespace yubi {
namespace {

std::string ErrorOf(const std::string& yaml) {
  try {
    Rig::FromYaml(YamlNode::LoadString(yaml, "r.yaml"));
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

const char* kGood = R"(format: yubi.rig/1
cameras:
  - name: a
    width: 640
    height: 480
    camera_matrix: [500, 501, 320, 240]
    dist_coeffs: [-0.1, 0.01, 0.001, -0.002, 0.0]
    cam_from_world:
      rotation_vector: [0.1, -0.2, 0.3]
      translation: [10, 20, 1000]
    quality: {reprojection_rms_px: 0.07}
  - name: b
    width: 640
    height: 480
    camera_matrix: [500, 500, 320, 240]
    dist_coeffs: [0, 0, 0, 0, 0]
    cam_from_world:
      rotation_matrix: [1, 0, 0, 0, 1, 0, 0, 0, 1]
      translation: [0, 0, 500]
quality: {wand_length_std_mm: 0.05}
)";

TEST(Rig, RoundTripIsExact) {
  const Rig rig = Rig::FromYaml(YamlNode::LoadString(kGood, "r.yaml"));
  ASSERT_EQ(rig.cameras.size(), 2u);
  const auto path = std::filesystem::temp_directory_path() / "yubi_rig_roundtrip.yaml";
  rig.Save(path.string());
  const Rig back = Rig::Load(path.string());
  ASSERT_EQ(back.cameras.size(), 2u);
  for (size_t i = 0; i < 2; ++i) {
    const PinholeCamera& a = rig.cameras[i];
    const PinholeCamera& b = back.cameras[i];
    EXPECT_EQ(a.name, b.name);
    EXPECT_EQ(a.width, b.width);
    EXPECT_EQ(a.height, b.height);
    EXPECT_EQ(a.intrinsics(), b.intrinsics());
    EXPECT_EQ(a.dist, b.dist);
    EXPECT_EQ((a.rotation - b.rotation).cwiseAbs().maxCoeff(), 0.0);
    EXPECT_EQ((a.translation - b.translation).cwiseAbs().maxCoeff(), 0.0);
  }
  EXPECT_DOUBLE_EQ(back.camera_quality.at("a").at("reprojection_rms_px"), 0.07);
  EXPECT_DOUBLE_EQ(back.quality.at("wand_length_std_mm"), 0.05);
  // The rotation vector read in equals the one given.
  EXPECT_LT((back.cameras[0].RotationVector() - Eigen::Vector3d(0.1, -0.2, 0.3)).norm(), 1e-12);
  std::filesystem::remove(path);
}

TEST(Rig, BadInputNamesLineAndKey) {
  std::string bad = kGood;
  bad.replace(bad.find("width: 640"), 10, "width: abc");
  EXPECT_NE(ErrorOf(bad).find("r.yaml:4:12: cameras[0].width: expected a whole number"),
            std::string::npos)
      << ErrorOf(bad);

  bad = kGood;
  bad.replace(bad.find("[-0.1, 0.01, 0.001, -0.002, 0.0]"), 32, "[1, 2]");
  EXPECT_NE(ErrorOf(bad).find("cameras[0].dist_coeffs: expected a list of 5 values"),
            std::string::npos)
      << ErrorOf(bad);

  bad = kGood;
  bad.replace(bad.find("    quality: {rep"), 4, "    colour: 3\n    ");
  EXPECT_NE(ErrorOf(bad).find("cameras[0].colour: unknown key"), std::string::npos) << ErrorOf(bad);

  bad = kGood;
  bad.replace(bad.find("[1, 0, 0, 0, 1"), 14, "[2, 0, 0, 0, 1");
  EXPECT_NE(ErrorOf(bad).find("not a rotation matrix"), std::string::npos) << ErrorOf(bad);

  bad = kGood;
  bad.replace(bad.find("name: b"), 7, "name: a");
  EXPECT_NE(ErrorOf(bad).find("named twice"), std::string::npos) << ErrorOf(bad);

  bad = kGood;
  bad.replace(bad.find("[500, 501"), 9, "[-5, 501");
  EXPECT_NE(ErrorOf(bad).find("must be positive"), std::string::npos) << ErrorOf(bad);

  EXPECT_NE(ErrorOf("cameras: []\n").find("at least one camera"), std::string::npos);
  EXPECT_NE(ErrorOf("format: other/2\ncameras: []\n").find("unsupported format"),
            std::string::npos);
}

TEST(Rig, UnwritablePathIsAnError) {
  const Rig rig = Rig::FromYaml(YamlNode::LoadString(kGood, "r.yaml"));
  EXPECT_THROW(rig.Save("/nonexistent-dir/rig.yaml"), InputError);
}

}  // namespace
}  // namespace yubi

namespace yubi {
namespace {

TEST(Rig, ScaledKeepsTheGeometry) {
  const Rig rig = Rig::Load(std::string(YUBI_SOURCE_DIR) + "/configs/demo_rig.yaml");
  const Rig half = rig.Scaled(0.5);
  ASSERT_EQ(half.cameras.size(), rig.cameras.size());
  const Eigen::Vector3d p(12, 140, -30);
  for (size_t i = 0; i < rig.cameras.size(); ++i) {
    EXPECT_EQ(half.cameras[i].width, rig.cameras[i].width / 2);
    Eigen::Vector2d a, b;
    ASSERT_TRUE(rig.cameras[i].Project(p, &a));
    ASSERT_TRUE(half.cameras[i].Project(p, &b));
    // The same ray lands on the same spot of the smaller image (pixel centres at integers).
    EXPECT_LT((b - ((a.array() + 0.5) * 0.5 - 0.5).matrix()).norm(), 1e-9);
    EXPECT_LT((half.cameras[i].Center() - rig.cameras[i].Center()).norm(), 1e-9);
  }
}

}  // namespace
}  // namespace yubi
