#pragma once

#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <zmq.hpp>

#include "capture/frame_sync.h"
#include "model/joints.h"
#include "server/config.h"
#include "server/recorder.h"
#include "server/stream_json.h"
#include "tracking/markers_csv.h"

namespace yubi {

// One frame set after tracking and the model, as the sinks get it.
struct TrackedFrameSet {
  FrameSet* set =
      nullptr;  // the cameras' results; a sink that keeps them (the recorder) moves them
  const MarkerFrame* markers = nullptr;  // labelled, with the model's filled joints
  const HandJoints* hand = nullptr;
  int64_t latency_us = 0;  // from the set's last camera frame to now
};

// Where a session's tracked frame sets go: the stream, a recording; later a viewer. The service
// hands every set to each sink in turn on its frame loop's thread, the one that moves the set's
// results last. A sink never waits: what it cannot take at once it drops (and counts) or queues.
class FrameSetSink {
 public:
  virtual ~FrameSetSink() = default;
  virtual void Consume(const TrackedFrameSet& frame) = 0;
  // The status object (yubi.status/1), about once a second.
  virtual void Status(const std::string& status_json) {}
};

// The stream (docs/protocol.md): topics `frame` and `status` on a ZeroMQ PUB socket. A slow
// subscriber loses messages (the socket's high-water mark), never the service its time.
class PublisherSink : public FrameSetSink {
 public:
  // Binds server.pub (a CURVE server when the config has keys; the ZAP handler must exist).
  // Throws InputError naming the endpoint when it cannot be bound.
  PublisherSink(zmq::context_t* ctx, const ServerConfig& server, FrameJsonOptions json);
  void Consume(const TrackedFrameSet& frame) override;
  void Status(const std::string& status_json) override;

 private:
  void Send(const std::string& topic, const std::string& json);
  zmq::socket_t socket_;
  FrameJsonOptions json_;
};

// Live recording (server/recorder.h) of the frame sets between Start and Stop, started and stopped
// from any thread (the control requests) while the frame loop hands it sets.
class RecorderSink : public FrameSetSink {
 public:
  // Makes the recorder of a folder (throws InputError for an unusable one).
  using Factory = std::function<std::unique_ptr<LiveRecorder>(const std::string& dir, bool video)>;
  explicit RecorderSink(Factory make) : make_(std::move(make)) {}
  ~RecorderSink() override;  // finishes a recording in progress

  // Starts recording into `dir`; returns its folder. Throws InputError when a recording runs or the
  // folder cannot be recorded into. The recorder is made outside the lock the frame loop takes.
  std::string Start(const std::string& dir, bool video);
  // Stops and finalises the recording; nullopt when none runs. Throws when it cannot finish.
  std::optional<RecordingStatus> Stop();
  // The recording in progress, if any.
  std::optional<RecordingStatus> status() const;
  void Consume(const TrackedFrameSet& frame) override;

 private:
  Factory make_;
  mutable std::mutex mu_;
  std::unique_ptr<LiveRecorder> recorder_;
};

}  // namespace yubi
