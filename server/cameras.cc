#include "server/cameras.h"

#include "capture/aravis/aravis_camera.h"
#include "capture/playback/playback_camera.h"
#include "capture/v4l2/v4l2_camera.h"
#include "sim/synthetic_camera.h"
#include "util/error.h"

namespace yubi {

std::unique_ptr<Camera> MakeCamera(const CameraConfig& c, const CameraSources& s) {
  if (c.backend == "synthetic") {
    if (!s.world) throw InputError(c.name + ": a synthetic camera needs the synthetic world");
    const int index = s.world->rig().Find(c.name);
    if (index < 0) throw InputError(c.name + ": not a camera of the synthetic world's rig");
    SyntheticCameraOptions o;
    o.faults = c.faults;
    o.epoch = s.synthetic_epoch;
    o.world_frames = s.synthetic_world_frames;
    o.paced = s.synthetic_paced;
    o.prerender = s.synthetic_prerender;
    return std::make_unique<SyntheticCamera>(s.world, index, o);
  }
  if (c.backend == "playback") {
    if (!s.recording) throw InputError(c.name + ": a playback camera needs a recording (--source)");
    const int index = s.recording->info().FindCamera(c.name);
    if (index < 0)
      throw InputError(s.recording->dir() + ": the recording has no camera '" + c.name + "'");
    PlaybackOptions o;
    o.paced = s.playback_paced;
    o.loop = s.playback_loop;
    o.from_blobs = s.playback_from_blobs;
    o.from_regions = s.playback_from_regions && !s.playback_from_blobs;
    o.decode_threads = s.playback_decode_threads;
    return std::make_unique<PlaybackCamera>(s.recording, index, o);
  }
  if (c.backend == "v4l2") return std::make_unique<V4l2Camera>(c.name, c.device);
  if (c.backend == "aravis") return std::make_unique<AravisCamera>(c.name, c.id);
  throw InputError(c.name + ": unknown backend '" + c.backend + "'");
}

}  // namespace yubi
