#include "server/sinks.h"

#include "server/control.h"
#include "util/error.h"

namespace yubi {
namespace {

constexpr int kPubHighWaterMark = 256;  // messages per subscriber before PUB drops for it

}  // namespace

PublisherSink::PublisherSink(zmq::context_t* ctx, const ServerConfig& server, FrameJsonOptions json)
    : socket_(*ctx, zmq::socket_type::pub), json_(json) {
  socket_.set(zmq::sockopt::sndhwm, kPubHighWaterMark);
  socket_.set(zmq::sockopt::linger, 0);
  BindServerSocket(&socket_, server, server.pub);
}

void PublisherSink::Send(const std::string& topic, const std::string& json) {
  socket_.send(zmq::buffer(topic), zmq::send_flags::sndmore | zmq::send_flags::dontwait);
  socket_.send(zmq::buffer(json), zmq::send_flags::dontwait);
}

void PublisherSink::Consume(const TrackedFrameSet& f) {
  Send("frame", FrameJson(*f.set, *f.markers, *f.hand, f.latency_us, json_));
}

void PublisherSink::Status(const std::string& status_json) { Send("status", status_json); }

RecorderSink::~RecorderSink() {
  std::unique_ptr<LiveRecorder> r;
  {
    std::lock_guard<std::mutex> lock(mu_);
    r = std::move(recorder_);
  }
  if (r) r->Finish();
}

std::string RecorderSink::Start(const std::string& dir, bool video) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (recorder_) throw InputError("already recording into " + recorder_->dir());
  }
  // Made outside the lock the frame loop takes for every set: opening the files takes a while.
  std::unique_ptr<LiveRecorder> r = make_(dir, video);
  const std::string made = r->dir();
  std::lock_guard<std::mutex> lock(mu_);
  if (recorder_) throw InputError("already recording into " + recorder_->dir());
  recorder_ = std::move(r);
  return made;
}

std::optional<RecordingStatus> RecorderSink::Stop() {
  std::unique_ptr<LiveRecorder> r;
  {
    std::lock_guard<std::mutex> lock(mu_);
    r = std::move(recorder_);
  }
  if (!r) return std::nullopt;
  r->Finish();
  // Counted from what was written: the same numbers as the files.
  return RecordingStatus{r->dir(), r->summary(), r->error()};
}

std::optional<RecordingStatus> RecorderSink::status() const {
  std::lock_guard<std::mutex> lock(mu_);
  if (!recorder_) return std::nullopt;
  return RecordingStatus{recorder_->dir(), recorder_->summary(), recorder_->error()};
}

void RecorderSink::Consume(const TrackedFrameSet& f) {
  std::lock_guard<std::mutex> lock(mu_);
  if (recorder_) recorder_->Add(std::move(*f.set), f.markers);
}

}  // namespace yubi
