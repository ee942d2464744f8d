#pragma once

#include <atomic>
#include <memory>
#include <vector>

#include "capture/camera.h"
#include "sim/world.h"

namespace yubi {

// Faults a synthetic camera can be told to have, to test what the pipeline does about them.
struct SyntheticFaults {
  double unplug_at_s = -1;  // from this time on the camera is lost (Grab returns kLost)...
  double unplug_for_s = 0;  // ...for this long; then Reopen() brings it back
  double stall_at_s = -1;   // from this time on it delivers nothing (timeouts)...
  double stall_for_s = 0;   // ...for this long
  // >0: the faults above come back with this period (their times are then within one period).
  double repeat_every_s = 0;
  // While this is true the camera is unplugged: Grab returns kLost and Reopen fails (a switch for
  // tests, independent of the fault clock).
  std::shared_ptr<const std::atomic<bool>> unplugged;
};

struct SyntheticCameraOptions {
  bool paced = true;  // deliver at the world's frame rate (false: as fast as possible)
  int prerender = 0;  // >0: render this many frames at Configure and cycle them (benchmarks)
  SyntheticFaults faults;
  // CLOCK_MONOTONIC time of frame 0, shared by the cameras of one world so that they expose frame k
  // together (a synchronised rig). Read at Start(): set it after every camera is configured.
  // Unset or <0: the first Start().
  std::shared_ptr<const std::atomic<int64_t>> epoch;
  int64_t epoch_ns = -1;  // a fixed epoch, when `epoch` is not given
  // >0: frame k shows the world's frame CycledWorldFrame(k, this) (its id and time stay k's):
  // cameras whose frame ids count from a shared clock (camera nodes) show a bounded motion.
  int64_t world_frames = 0;
};

// The world frame a camera shows at frame `frame` when the world's motion is `period` frames long:
// the motion played forwards, then backwards, and again, so that the hand never jumps (a jump
// back to the start would have every labeller find the hand again from scratch).
inline int64_t CycledWorldFrame(int64_t frame, int64_t period) {
  if (period <= 0) return frame;
  const int64_t r = frame % (2 * period);
  return r < period ? r : 2 * period - 1 - r;
}

// A camera of the synthetic world: renders its view of every frame on its own thread, into a fixed
// pool of buffers, and delivers the frames the world does not drop (frame ids then skip, as a real
// camera's do). Frame k's device timestamp is k / fps plus the camera's time offset (when the world
// gives it one), and it is delivered at that time.
class SyntheticCamera : public Camera {
 public:
  SyntheticCamera(std::shared_ptr<const SyntheticWorld> world, int rig_camera,
                  SyntheticCameraOptions options);

  ~SyntheticCamera() override;

 protected:
  Status DoOpen() override;
  Status DoConfigure(const CameraSettings& settings) override;
  Status DoStart() override;
  GrabStatus DoGrab(int timeout_ms, Frame* frame) override;
  Status DoStop() override;
  void DoClose() override;
  // Back to configured (the pool is kept) once the fault is over.
  Status DoReopen(const CameraSettings& settings) override;

 private:
  double Elapsed() const;  // seconds since the first Start (the fault clock)
  int64_t WorldFrame(int64_t frame) const { return CycledWorldFrame(frame, options_.world_frames); }

  std::shared_ptr<const SyntheticWorld> world_;
  int cam_;
  SyntheticCameraOptions options_;
  std::vector<std::vector<uint8_t>> pool_;
  size_t next_buffer_ = 0;
  int64_t next_frame_ = 0;
  int64_t start_ns_ = 0;  // when frame 0 is due
  int64_t first_start_ns_ = -1;
  std::vector<int64_t> prerendered_ids_;
};

}  // namespace yubi
