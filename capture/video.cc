#include "capture/video.h"

extern "C" {
#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libavutil/imgutils.h>
#include <libavutil/opt.h>
}

#include <cstdarg>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <map>
#include <mutex>
#include <vector>

#include "util/error.h"

namespace yubi {
namespace {

std::string AvError(int err) {
  char buf[AV_ERROR_MAX_STRING_SIZE] = {0};
  av_strerror(err, buf, sizeof(buf));
  return buf;
}

// FFV1 checks each slice's CRC but only logs a mismatch, and hides the slice with the one of the
// frame before. The decoders of VideoReaders are watched here: an error one logs marks the frame it
// is decoding as damaged (it is then refused, not returned patched).
std::mutex g_watch_mu;
std::map<const void*, std::string>& Watched() {
  static std::map<const void*, std::string> watched;  // decoder → its first error since cleared
  return watched;
}

void WatchingLogCallback(void* avcl, int level, const char* fmt, va_list vl) {
  if (avcl != nullptr && level <= AV_LOG_ERROR) {
    std::lock_guard<std::mutex> lock(g_watch_mu);
    const auto it = Watched().find(avcl);
    if (it != Watched().end()) {
      if (it->second.empty()) {
        char buf[256];
        va_list copy;
        va_copy(copy, vl);
        std::vsnprintf(buf, sizeof(buf), fmt, copy);
        va_end(copy);
        std::string msg = buf;
        while (!msg.empty() && (msg.back() == '\n' || msg.back() == '!')) msg.pop_back();
        it->second = msg.empty() ? "decoder error" : msg;
      }
      return;  // said by the reader's error, with the file and frame
    }
  }
  av_log_default_callback(avcl, level, fmt, vl);
}

void Watch(const void* dec) {
  static std::once_flag once;
  std::call_once(once, [] { av_log_set_callback(WatchingLogCallback); });
  std::lock_guard<std::mutex> lock(g_watch_mu);
  Watched()[dec].clear();
}

void Unwatch(const void* dec) {
  std::lock_guard<std::mutex> lock(g_watch_mu);
  Watched().erase(dec);
}

// The error the decoder logged since the last call, and clears it; empty when none.
std::string TakeLoggedError(const void* dec) {
  std::lock_guard<std::mutex> lock(g_watch_mu);
  std::string e;
  std::swap(e, Watched()[dec]);
  return e;
}

}  // namespace

VideoCodec CodecForPath(const std::string& path) {
  const std::string ext = std::filesystem::path(path).extension().string();
  if (ext == ".mkv") return VideoCodec::kFfv1;
  if (ext == ".avi") return VideoCodec::kRaw;
  throw InputError(path + ": unknown video type '" + ext + "' (expected .mkv or .avi)");
}

struct VideoWriter::Impl {
  std::string path;
  int width = 0, height = 0;
  AVFormatContext* fmt = nullptr;
  AVCodecContext* enc = nullptr;
  AVStream* stream = nullptr;
  AVFrame* frame = nullptr;
  AVPacket* pkt = nullptr;
  int64_t pts = 0;
  bool closed = false;

  void Fail(const std::string& what, int err) {
    throw InputError(path + ": " + what + (err != 0 ? ": " + AvError(err) : ""));
  }

  void Drain(bool flush) {
    int ret = avcodec_send_frame(enc, flush ? nullptr : frame);
    if (ret < 0 && !(flush && ret == AVERROR_EOF)) Fail("encoding failed", ret);
    while (true) {
      ret = avcodec_receive_packet(enc, pkt);
      if (ret == AVERROR(EAGAIN) || ret == AVERROR_EOF) break;
      if (ret < 0) Fail("encoding failed", ret);
      av_packet_rescale_ts(pkt, enc->time_base, stream->time_base);
      pkt->stream_index = stream->index;
      ret = av_interleaved_write_frame(fmt, pkt);
      if (ret < 0) Fail("write failed", ret);
    }
  }

  ~Impl() {
    if (frame) av_frame_free(&frame);
    if (pkt) av_packet_free(&pkt);
    if (enc) avcodec_free_context(&enc);
    if (fmt) {
      if (fmt->pb && !(fmt->oformat->flags & AVFMT_NOFILE)) avio_closep(&fmt->pb);
      avformat_free_context(fmt);
    }
  }
};

VideoWriter::VideoWriter(const std::string& path, int width, int height, double fps, int threads)
    : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.path = path;
  m.width = width;
  m.height = height;
  const VideoCodec kind = CodecForPath(path);
  av_log_set_level(AV_LOG_ERROR);
  int ret = avformat_alloc_output_context2(
      &m.fmt, nullptr, kind == VideoCodec::kFfv1 ? "matroska" : "avi", path.c_str());
  if (ret < 0 || !m.fmt) m.Fail("cannot create video container", ret);
  // Same frames, same file: no random UIDs or encoder strings that vary between runs.
  m.fmt->flags |= AVFMT_FLAG_BITEXACT;
  const AVCodec* codec =
      avcodec_find_encoder(kind == VideoCodec::kFfv1 ? AV_CODEC_ID_FFV1 : AV_CODEC_ID_RAWVIDEO);
  if (!codec) m.Fail("this libavcodec has no encoder for the video", 0);
  m.stream = avformat_new_stream(m.fmt, nullptr);
  m.enc = avcodec_alloc_context3(codec);
  m.enc->width = width;
  m.enc->height = height;
  m.enc->pix_fmt = AV_PIX_FMT_GRAY8;
  // A fine time base keeps non-integer rates exact enough; each frame advances by one tick of
  // 1/fps.
  const AVRational rate = av_d2q(fps, 1000000);
  m.enc->time_base = av_inv_q(rate);
  m.enc->framerate = rate;
  m.enc->gop_size = 1;
  m.enc->flags |= AV_CODEC_FLAG_BITEXACT;
  if (kind == VideoCodec::kFfv1) {
    av_opt_set_int(m.enc->priv_data, "slicecrc", 1, 0);
    m.enc->level = 3;
    // Slices are what FFV1 encodes in parallel; more of them than threads only costs size.
    m.enc->thread_count = threads > 0 ? threads : 1;
    m.enc->thread_type = FF_THREAD_SLICE;
    av_opt_set_int(m.enc->priv_data, "slices", threads > 4 ? 16 : 4, 0);
  }
  if (m.fmt->oformat->flags & AVFMT_GLOBALHEADER) m.enc->flags |= AV_CODEC_FLAG_GLOBAL_HEADER;
  ret = avcodec_open2(m.enc, codec, nullptr);
  if (ret < 0) m.Fail("cannot open the video encoder", ret);
  ret = avcodec_parameters_from_context(m.stream->codecpar, m.enc);
  if (ret < 0) m.Fail("cannot set up the video stream", ret);
  m.stream->time_base = m.enc->time_base;
  m.stream->avg_frame_rate = rate;
  ret = avio_open(&m.fmt->pb, path.c_str(), AVIO_FLAG_WRITE);
  if (ret < 0) m.Fail("cannot be created", ret);
  ret = avformat_write_header(m.fmt, nullptr);
  if (ret < 0) m.Fail("cannot write the video header", ret);
  m.frame = av_frame_alloc();
  m.frame->format = AV_PIX_FMT_GRAY8;
  m.frame->width = width;
  m.frame->height = height;
  ret = av_frame_get_buffer(m.frame, 0);
  if (ret < 0) m.Fail("out of memory", ret);
  m.pkt = av_packet_alloc();
}

VideoWriter::~VideoWriter() {
  try {
    Close();
  } catch (...) {
    // A destructor must not throw; Close() reports errors to callers that call it.
  }
}

void VideoWriter::Write(const uint8_t* data, int stride) {
  Impl& m = *impl_;
  if (m.closed) m.Fail("write after close", 0);
  int ret = av_frame_make_writable(m.frame);
  if (ret < 0) m.Fail("out of memory", ret);
  for (int y = 0; y < m.height; ++y)
    std::memcpy(m.frame->data[0] + static_cast<size_t>(y) * m.frame->linesize[0],
                data + static_cast<size_t>(y) * stride, m.width);
  m.frame->pts = m.pts++;
  m.Drain(false);
}

void VideoWriter::Flush() {
  Impl& m = *impl_;
  if (m.closed) return;
  av_interleaved_write_frame(m.fmt, nullptr);
  // A null packet makes a flushable muxer (Matroska) close its open cluster: without it the
  // cluster, megabytes of frames, lives only in memory and a crash loses it.
  av_write_frame(m.fmt, nullptr);
  if (m.fmt->pb) avio_flush(m.fmt->pb);
}

void VideoWriter::Close() {
  Impl& m = *impl_;
  if (m.closed) return;
  m.closed = true;
  m.Drain(true);
  const int ret = av_write_trailer(m.fmt);
  if (ret < 0) m.Fail("cannot finish the video", ret);
  avio_closep(&m.fmt->pb);
}

int64_t VideoWriter::frames_written() const { return impl_->pts; }

struct VideoReader::Impl {
  std::string path;
  AVFormatContext* fmt = nullptr;
  AVCodecContext* dec = nullptr;
  AVFrame* frame = nullptr;
  AVPacket* pkt = nullptr;
  int stream = -1;
  bool eof_sent = false;
  int64_t packets = 0;  // the video's packets sent to the decoder (one a frame)

  void Fail(const std::string& what, int err) {
    throw InputError(path + ": " + what + (err != 0 ? ": " + AvError(err) : ""));
  }

  ~Impl() {
    if (frame) av_frame_free(&frame);
    if (pkt) av_packet_free(&pkt);
    if (dec) {
      Unwatch(dec);
      avcodec_free_context(&dec);
    }
    if (fmt) avformat_close_input(&fmt);
  }
};

VideoReader::VideoReader(const std::string& path, int threads) : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.path = path;
  if (!std::filesystem::exists(path)) throw InputError(path + ": video file missing");
  av_log_set_level(AV_LOG_ERROR);
  int ret = avformat_open_input(&m.fmt, path.c_str(), nullptr, nullptr);
  if (ret < 0) m.Fail("cannot open the video", ret);
  ret = avformat_find_stream_info(m.fmt, nullptr);
  if (ret < 0) m.Fail("cannot read the video's stream information", ret);
  const AVCodec* codec = nullptr;
  m.stream = av_find_best_stream(m.fmt, AVMEDIA_TYPE_VIDEO, -1, -1, &codec, 0);
  if (m.stream < 0 || !codec) m.Fail("no video stream", m.stream < 0 ? m.stream : 0);
  m.dec = avcodec_alloc_context3(codec);
  avcodec_parameters_to_context(m.dec, m.fmt->streams[m.stream]->codecpar);
  // FFV1 decodes its slices in parallel.
  m.dec->thread_count = threads > 0 ? threads : 1;
  m.dec->thread_type = FF_THREAD_SLICE;
  // A slice whose checksum fails is an error, not an image patched from the one before.
  m.dec->err_recognition |= AV_EF_CRCCHECK | AV_EF_EXPLODE;
  Watch(m.dec);
  ret = avcodec_open2(m.dec, codec, nullptr);
  if (ret < 0) m.Fail("cannot open the video decoder", ret);
  TakeLoggedError(m.dec);
  if (m.dec->pix_fmt != AV_PIX_FMT_GRAY8)
    m.Fail(std::string("not 8-bit grey video (pixel format ") +
               (av_get_pix_fmt_name(m.dec->pix_fmt) ? av_get_pix_fmt_name(m.dec->pix_fmt) : "?") +
               ")",
           0);
  m.frame = av_frame_alloc();
  m.pkt = av_packet_alloc();
}

VideoReader::~VideoReader() = default;

int VideoReader::width() const { return impl_->dec->width; }
int VideoReader::height() const { return impl_->dec->height; }
const std::string& VideoReader::path() const { return impl_->path; }

bool VideoReader::Read(uint8_t* out) {
  Impl& m = *impl_;
  while (true) {
    int ret = avcodec_receive_frame(m.dec, m.frame);
    if (ret == 0) {
      // One packet a frame, decoded as it is sent: what the decoder logged is about this frame.
      if (const std::string logged = TakeLoggedError(m.dec); !logged.empty()) {
        av_frame_unref(m.frame);
        m.Fail("frame " + std::to_string(m.packets - 1) + " of the video is damaged: " + logged, 0);
      }
      if (m.frame->width != m.dec->width || m.frame->height != m.dec->height ||
          m.frame->format != AV_PIX_FMT_GRAY8)
        m.Fail("frame size or format changed inside the video", 0);
      for (int y = 0; y < m.frame->height; ++y)
        std::memcpy(out + static_cast<size_t>(y) * m.frame->width,
                    m.frame->data[0] + static_cast<size_t>(y) * m.frame->linesize[0],
                    m.frame->width);
      av_frame_unref(m.frame);
      return true;
    }
    if (ret == AVERROR_EOF) return false;
    if (ret != AVERROR(EAGAIN))
      m.Fail("frame " + std::to_string(m.packets - 1) + " of the video is damaged", ret);
    if (m.eof_sent) return false;
    ret = av_read_frame(m.fmt, m.pkt);
    if (ret < 0) {
      m.eof_sent = true;
      avcodec_send_packet(m.dec, nullptr);
      continue;
    }
    if (m.pkt->stream_index == m.stream) {
      ret = avcodec_send_packet(m.dec, m.pkt);
      av_packet_unref(m.pkt);
      ++m.packets;
      // A damaged frame (bytes overwritten, the last one of a file cut by a crash): the frames
      // after it are whole images of their own and still decode.
      if (ret < 0 && ret != AVERROR(EAGAIN)) {
        const std::string logged = TakeLoggedError(m.dec);
        m.Fail("frame " + std::to_string(m.packets - 1) + " of the video is damaged" +
                   (logged.empty() ? "" : ": " + logged),
               ret);
      }
    } else {
      av_packet_unref(m.pkt);
    }
  }
}

int64_t CountVideoFrames(const std::string& path) {
  if (!std::filesystem::exists(path)) throw InputError(path + ": video file missing");
  AVFormatContext* fmt = nullptr;
  int ret = avformat_open_input(&fmt, path.c_str(), nullptr, nullptr);
  if (ret < 0) throw InputError(path + ": cannot open the video: " + AvError(ret));
  ret = avformat_find_stream_info(fmt, nullptr);
  const int stream =
      ret < 0 ? ret : av_find_best_stream(fmt, AVMEDIA_TYPE_VIDEO, -1, -1, nullptr, 0);
  if (stream < 0) {
    avformat_close_input(&fmt);
    throw InputError(path + ": no video stream");
  }
  AVPacket* pkt = av_packet_alloc();
  int64_t n = 0;
  while (av_read_frame(fmt, pkt) >= 0) {
    if (pkt->stream_index == stream && pkt->size > 0) ++n;
    av_packet_unref(pkt);
  }
  av_packet_free(&pkt);
  avformat_close_input(&fmt);
  return n;
}

}  // namespace yubi
