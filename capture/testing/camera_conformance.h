#pragma once

#include <gtest/gtest.h>

#include <functional>
#include <memory>
#include <string>

#include "capture/camera.h"

namespace yubi {

// One backend as the camera conformance test drives it through the state table of camera.h.
class ConformanceBackend {
 public:
  virtual ~ConformanceBackend() = default;
  // A camera that opens, configures with Settings() and streams frames.
  virtual std::unique_ptr<Camera> Make() = 0;
  virtual CameraSettings Settings() const { return CameraSettings(); }
  // A camera whose Open fails; nullptr: the backend has none to offer.
  virtual std::unique_ptr<Camera> MakeUnopenable() { return nullptr; }
  // Makes the streaming `camera` lost at its next Grab and keeps it away (Reopen fails) until
  // Replug; false: the backend cannot be unplugged in a test.
  virtual bool Unplug(Camera* camera) { return false; }
  virtual void Replug(Camera* camera) {}
};

struct ConformanceCase {
  std::string name;  // letters, digits and _ only (it names the test)
  std::function<std::unique_ptr<ConformanceBackend>()> make;
};

// The parameterised suite (camera_conformance.cc); a backend's test binary instantiates it:
//   INSTANTIATE_TEST_SUITE_P(Backend, CameraConformance,
//                            ::testing::Values(ConformanceCase{"name", [] { return ...; }}),
//                            ConformanceCaseName);
class CameraConformance : public ::testing::TestWithParam<ConformanceCase> {
 protected:
  void SetUp() override;
  // Make(), checked.
  std::unique_ptr<Camera> MakeCamera();
  std::unique_ptr<ConformanceBackend> backend_;
};

std::string ConformanceCaseName(const ::testing::TestParamInfo<ConformanceCase>& info);

}  // namespace yubi
