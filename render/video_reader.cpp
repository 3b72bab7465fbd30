#include "render/video.h"

extern "C" {
#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libavutil/imgutils.h>
#include <libswscale/swscale.h>
}

#include <opencv2/core.hpp>

#include "render/libav.h"

namespace feri::render {

using libav::check;
using libav::fail;
using libav::FramePtr;
using libav::init_av;
using libav::make_frame;
using libav::make_packet;
using libav::PacketPtr;
using libav::take_log;

struct VideoReader::Impl {
  std::string path;
  AVFormatContext* fmt = nullptr;
  AVCodecContext* dec = nullptr;
  SwsContext* sws = nullptr;
  int stream = -1, audio_stream = -1;
  FramePtr frame = make_frame();
  PacketPtr pkt = make_packet();
  bool eof_sent = false;

  ~Impl() {
    sws_freeContext(sws);
    avcodec_free_context(&dec);
    avformat_close_input(&fmt);
  }
  AVStream* st() const { return fmt->streams[stream]; }

  void to_bgr(cv::Mat& bgr) {
    const AVFrame* f = frame.get();
    bgr.create(f->height, f->width, CV_8UC3);
    if (f->format == AV_PIX_FMT_BGR0 || f->format == AV_PIX_FMT_BGRA) {
      for (int y = 0; y < f->height; ++y) {
        const uint8_t* s = f->data[0] + size_t(y) * size_t(f->linesize[0]);
        uchar* d = bgr.ptr(y);
        for (int x = 0; x < f->width; ++x, s += 4, d += 3) d[0] = s[0], d[1] = s[1], d[2] = s[2];
      }
      return;
    }
    sws = sws_getCachedContext(sws, f->width, f->height, AVPixelFormat(f->format), f->width, f->height,
                               AV_PIX_FMT_BGR24, SWS_BILINEAR | SWS_ACCURATE_RND, nullptr, nullptr, nullptr);
    if (!sws) fail(path, "cannot convert the pixel format " + std::string(av_get_pix_fmt_name(AVPixelFormat(f->format))));
    int cs = f->colorspace == AVCOL_SPC_BT709 ? SWS_CS_ITU709 : SWS_CS_ITU601;
    const int* coef = sws_getCoefficients(cs);
    int full = f->color_range == AVCOL_RANGE_JPEG || f->format == AV_PIX_FMT_YUVJ420P || f->format == AV_PIX_FMT_YUVJ444P;
    sws_setColorspaceDetails(sws, coef, full, coef, 1, 0, 1 << 16, 1 << 16);
    uint8_t* dst[1] = {bgr.data};
    int stride[1] = {int(bgr.step[0])};
    sws_scale(sws, f->data, f->linesize, 0, f->height, dst, stride);
  }
};

VideoReader::VideoReader(const std::string& path) : impl_(std::make_unique<Impl>()) {
  init_av();
  take_log();
  Impl& m = *impl_;
  m.path = path;
  // "-" is standard input, through libav's pipe protocol (read once, in order).
  const std::string url = path == "-" ? "pipe:0" : path;
  check(avformat_open_input(&m.fmt, url.c_str(), nullptr, nullptr), path, "cannot open video");
  check(avformat_find_stream_info(m.fmt, nullptr), path, "cannot read stream information");
  const AVCodec* codec = nullptr;
  m.stream = av_find_best_stream(m.fmt, AVMEDIA_TYPE_VIDEO, -1, -1, &codec, 0);
  if (m.stream < 0 || !codec) fail(path, "no video stream that libav can decode");
  m.audio_stream = av_find_best_stream(m.fmt, AVMEDIA_TYPE_AUDIO, -1, m.stream, nullptr, 0);
  m.dec = avcodec_alloc_context3(codec);
  check(avcodec_parameters_to_context(m.dec, m.st()->codecpar), path, "bad video parameters");
  m.dec->pkt_timebase = m.st()->time_base;
  m.dec->thread_count = 0;
  check(avcodec_open2(m.dec, codec, nullptr), path, "cannot open the video decoder");
  for (unsigned i = 0; i < m.fmt->nb_streams; ++i)
    if (int(i) != m.stream && int(i) != m.audio_stream) m.fmt->streams[i]->discard = AVDISCARD_ALL;
}

VideoReader::~VideoReader() = default;

bool VideoReader::read(cv::Mat& bgr) {
  Impl& m = *impl_;
  for (;;) {
    int err = avcodec_receive_frame(m.dec, m.frame.get());
    if (err == 0) {
      m.to_bgr(bgr);
      av_frame_unref(m.frame.get());
      return true;
    }
    if (err == AVERROR_EOF) return false;
    if (err != AVERROR(EAGAIN)) check(err, m.path, "cannot decode video");
    if (m.eof_sent) return false;
    err = av_read_frame(m.fmt, m.pkt.get());
    if (err == AVERROR_EOF) {
      avcodec_send_packet(m.dec, nullptr);
      m.eof_sent = true;
      continue;
    }
    check(err, m.path, "cannot read video");
    if (m.pkt->stream_index == m.stream) {
      err = avcodec_send_packet(m.dec, m.pkt.get());
      av_packet_unref(m.pkt.get());
      if (err < 0 && err != AVERROR(EAGAIN)) check(err, m.path, "cannot decode video");
    } else {
      av_packet_unref(m.pkt.get());
    }
  }
}

cv::Size VideoReader::size() const { return {impl_->dec->width, impl_->dec->height}; }
fap::Rational VideoReader::rate() const {
  AVRational r = impl_->st()->avg_frame_rate;
  if (r.num <= 0 || r.den <= 0) r = av_guess_frame_rate(impl_->fmt, impl_->st(), nullptr);
  return {r.num, r.den};
}
int64_t VideoReader::frame_count() const {
  int64_t n = impl_->st()->nb_frames;
  return n > 0 ? n : -1;
}
double VideoReader::duration() const {
  const AVStream* s = impl_->st();
  if (s->duration == AV_NOPTS_VALUE) return impl_->fmt->duration > 0 ? double(impl_->fmt->duration) / AV_TIME_BASE : -1;
  return double(s->duration) * av_q2d(s->time_base);
}
std::string VideoReader::codec() const { return avcodec_get_name(impl_->st()->codecpar->codec_id); }
std::string VideoReader::pixel_format() const {
  const char* n = av_get_pix_fmt_name(impl_->dec->pix_fmt);
  return n ? n : "unknown";
}
VideoReader::Audio VideoReader::audio() const {
  Audio a;
  if (impl_->audio_stream < 0) return a;
  const AVStream* s = impl_->fmt->streams[impl_->audio_stream];
  a.present = true;
  a.codec = avcodec_get_name(s->codecpar->codec_id);
  a.sample_rate = s->codecpar->sample_rate;
  a.channels = s->codecpar->ch_layout.nb_channels;
  if (s->duration != AV_NOPTS_VALUE) a.duration = double(s->duration) * av_q2d(s->time_base);
  return a;
}

}  // namespace feri::render
