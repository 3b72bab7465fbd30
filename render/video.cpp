#include "render/video.h"

extern "C" {
#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libavutil/audio_fifo.h>
#include <libavutil/channel_layout.h>
#include <libavutil/imgutils.h>
#include <libavutil/opt.h>
#include <libswresample/swresample.h>
#include <libswscale/swscale.h>
}
#include <sys/stat.h>
#include <unistd.h>

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <numeric>
#include <vector>

#include "render/frame_pipe.h"
#include "render/image_sequence.h"
#include "render/libav.h"

namespace feri::render {
namespace {

// libav output through a descriptor the caller opened (an unnamed temporary file, standard
// output): writes loop over short writes; seeking works where the descriptor can seek.
int fd_write(void* opaque, uint8_t* buf, int size) {
  const int fd = int(reinterpret_cast<intptr_t>(opaque));
  for (int done = 0; done < size;) {
    const ssize_t n = ::write(fd, buf + done, size_t(size - done));
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return AVERROR(n < 0 ? errno : EIO);
    done += int(n);
  }
  return size;
}

int64_t fd_seek(void* opaque, int64_t offset, int whence) {
  const int fd = int(reinterpret_cast<intptr_t>(opaque));
  if (whence & AVSEEK_SIZE) {
    struct stat st {};
    return fstat(fd, &st) == 0 ? int64_t(st.st_size) : AVERROR(errno);
  }
  const off_t r = lseek(fd, off_t(offset), whence & ~AVSEEK_FORCE);
  return r < 0 ? AVERROR(errno) : int64_t(r);
}

AVIOContext* open_fd_io(int fd) {
  constexpr int kBuffer = 1 << 16;
  auto* buf = static_cast<unsigned char*>(av_malloc(kBuffer));
  if (!buf) return nullptr;
  const bool seekable = lseek(fd, 0, SEEK_CUR) >= 0;
  AVIOContext* io = avio_alloc_context(buf, kBuffer, 1, reinterpret_cast<void*>(intptr_t(fd)), nullptr, fd_write,
                                       seekable ? fd_seek : nullptr);
  if (!io) {
    av_free(buf);
    return nullptr;
  }
  io->seekable = seekable ? AVIO_SEEKABLE_NORMAL : 0;
  return io;
}

using namespace libav;

void default_warn(const std::string& s) { std::fprintf(stderr, "feri: warning: %s\n", s.c_str()); }

std::string lower_extension(const std::string& path) {
  std::string e = std::filesystem::path(path).extension().string();
  std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  return e;
}

// ---------------------------------------------------------------------------------------
// Sound: any file libav reads, decoded, resampled and encoded as AAC into `out`.

class AudioTrack {
 public:
  AudioTrack(const std::string& file, const std::string& out_path, AVFormatContext* out, int64_t bitrate)
      : file_(file), out_path_(out_path), out_(out) {
    check(avformat_open_input(&in_, file.c_str(), nullptr, nullptr), file, "cannot open sound file");
    check(avformat_find_stream_info(in_, nullptr), file, "cannot read stream information");
    const AVCodec* dec = nullptr;
    stream_ = av_find_best_stream(in_, AVMEDIA_TYPE_AUDIO, -1, -1, &dec, 0);
    if (stream_ < 0 || !dec) fail(file, "no audio stream that libav can decode");
    dec_ = avcodec_alloc_context3(dec);
    check(avcodec_parameters_to_context(dec_, in_->streams[stream_]->codecpar), file, "bad audio parameters");
    dec_->pkt_timebase = in_->streams[stream_]->time_base;
    check(avcodec_open2(dec_, dec, nullptr), file, "cannot open the audio decoder");
    if (dec_->ch_layout.order == AV_CHANNEL_ORDER_UNSPEC) {
      int n = dec_->ch_layout.nb_channels;
      av_channel_layout_uninit(&dec_->ch_layout);
      av_channel_layout_default(&dec_->ch_layout, n);
    }

    const AVCodec* enc = avcodec_find_encoder(AV_CODEC_ID_AAC);
    if (!enc) fail(out_path, "this libav has no AAC encoder");
    enc_ = avcodec_alloc_context3(enc);
    enc_->sample_fmt = AV_SAMPLE_FMT_FLTP;
    int rate = dec_->sample_rate > 0 ? dec_->sample_rate : 48000;
    if (enc->supported_samplerates) {
      bool ok = false;
      for (const int* r = enc->supported_samplerates; *r; ++r) ok |= *r == rate;
      if (!ok) rate = 48000;
    }
    enc_->sample_rate = rate;
    av_channel_layout_default(&enc_->ch_layout, std::min(2, std::max(1, dec_->ch_layout.nb_channels)));
    enc_->bit_rate = bitrate;
    enc_->time_base = AVRational{1, rate};
    if (out->oformat->flags & AVFMT_GLOBALHEADER) enc_->flags |= AV_CODEC_FLAG_GLOBAL_HEADER;
    check(avcodec_open2(enc_, enc, nullptr), out_path, "cannot open the AAC encoder");

    check(swr_alloc_set_opts2(&swr_, &enc_->ch_layout, enc_->sample_fmt, enc_->sample_rate, &dec_->ch_layout,
                              dec_->sample_fmt, dec_->sample_rate, 0, nullptr),
          file, "cannot set up the resampler");
    check(swr_init(swr_), file, "cannot set up the resampler");
    fifo_ = av_audio_fifo_alloc(enc_->sample_fmt, enc_->ch_layout.nb_channels, 4096);
    if (!fifo_) throw std::bad_alloc();

    st_ = avformat_new_stream(out, nullptr);
    if (!st_) fail(out_path, "cannot add the audio stream");
    check(avcodec_parameters_from_context(st_->codecpar, enc_), out_path, "cannot set audio stream parameters");
    st_->time_base = enc_->time_base;
    pkt_ = make_packet();
    in_pkt_ = make_packet();
    dec_frame_ = make_frame();
  }
  ~AudioTrack() {
    av_audio_fifo_free(fifo_);
    swr_free(&swr_);
    avcodec_free_context(&enc_);
    avcodec_free_context(&dec_);
    avformat_close_input(&in_);
  }

  // Encodes and muxes sound up to `seconds` (everything when infinite).
  void pump(double seconds) {
    const int fs = enc_->frame_size > 0 ? enc_->frame_size : 1024;
    while (double(sent_) / enc_->sample_rate < seconds) {
      if (av_audio_fifo_size(fifo_) >= fs) {
        send(fs);
        continue;
      }
      if (input_done_) {
        if (!flushed_) {
          int n = av_audio_fifo_size(fifo_);
          if (n > 0) send(n);
          check(avcodec_send_frame(enc_, nullptr), out_path_, "cannot flush the AAC encoder");
          drain();
          flushed_ = true;
        }
        return;
      }
      decode_more();
    }
  }
  double seconds() const { return double(sent_) / enc_->sample_rate; }  // after pump(inf)
  double source_seconds() const { return double(converted_) / enc_->sample_rate; }

 private:
  void decode_more() {
    int err = av_read_frame(in_, in_pkt_.get());
    if (err == AVERROR_EOF) {
      avcodec_send_packet(dec_, nullptr);
      receive_decoded();
      // Drain the resampler.
      convert(nullptr, 0);
      input_done_ = true;
      return;
    }
    check(err, file_, "cannot read sound");
    if (in_pkt_->stream_index == stream_) {
      err = avcodec_send_packet(dec_, in_pkt_.get());
      av_packet_unref(in_pkt_.get());
      if (err < 0 && err != AVERROR(EAGAIN)) check(err, file_, "cannot decode sound");
      receive_decoded();
    } else {
      av_packet_unref(in_pkt_.get());
    }
  }
  void receive_decoded() {
    for (;;) {
      int err = avcodec_receive_frame(dec_, dec_frame_.get());
      if (err == AVERROR(EAGAIN) || err == AVERROR_EOF) return;
      check(err, file_, "cannot decode sound");
      convert(const_cast<const uint8_t**>(dec_frame_->extended_data), dec_frame_->nb_samples);
      av_frame_unref(dec_frame_.get());
    }
  }
  void convert(const uint8_t** data, int n) {
    int cap = swr_get_out_samples(swr_, n);
    if (cap <= 0) return;
    FramePtr buf = make_frame();
    buf->format = enc_->sample_fmt;
    buf->nb_samples = cap;
    av_channel_layout_copy(&buf->ch_layout, &enc_->ch_layout);
    buf->sample_rate = enc_->sample_rate;
    check(av_frame_get_buffer(buf.get(), 0), out_path_, "out of memory for sound");
    int got = swr_convert(swr_, buf->extended_data, cap, data, n);
    check(got, file_, "cannot resample sound");
    if (got > 0) {
      if (av_audio_fifo_write(fifo_, reinterpret_cast<void**>(buf->extended_data), got) < got)
        fail(out_path_, "out of memory for sound");
      converted_ += got;
    }
  }
  void send(int n) {
    FramePtr f = make_frame();
    f->format = enc_->sample_fmt;
    f->nb_samples = n;
    av_channel_layout_copy(&f->ch_layout, &enc_->ch_layout);
    f->sample_rate = enc_->sample_rate;
    check(av_frame_get_buffer(f.get(), 0), out_path_, "out of memory for sound");
    av_audio_fifo_read(fifo_, reinterpret_cast<void**>(f->extended_data), n);
    f->pts = sent_;
    sent_ += n;
    check(avcodec_send_frame(enc_, f.get()), out_path_, "cannot encode sound");
    drain();
  }
  void drain() {
    for (;;) {
      int err = avcodec_receive_packet(enc_, pkt_.get());
      if (err == AVERROR(EAGAIN) || err == AVERROR_EOF) return;
      check(err, out_path_, "cannot encode sound");
      av_packet_rescale_ts(pkt_.get(), enc_->time_base, st_->time_base);
      pkt_->stream_index = st_->index;
      check(av_interleaved_write_frame(out_, pkt_.get()), out_path_, "cannot write sound");
    }
  }

  std::string file_, out_path_;
  AVFormatContext* out_;
  AVFormatContext* in_ = nullptr;
  int stream_ = -1;
  AVCodecContext* dec_ = nullptr;
  AVCodecContext* enc_ = nullptr;
  SwrContext* swr_ = nullptr;
  AVAudioFifo* fifo_ = nullptr;
  AVStream* st_ = nullptr;
  PacketPtr pkt_, in_pkt_;
  FramePtr dec_frame_;
  int64_t sent_ = 0, converted_ = 0;
  bool input_done_ = false, flushed_ = false;
};

// ---------------------------------------------------------------------------------------
// H.264 in MP4, Matroska or MPEG-TS, FFV1 in Matroska, raw YUV 4:4:4 in YUV4MPEG2.

enum class Codec { H264, Ffv1, Raw };

class AvWriter final : public VideoWriter {
 public:
  AvWriter(const std::string& path, cv::Size size, const VideoOptions& o, Codec codec, const char* muxer)
      : VideoWriter(path, size), codec_(codec), muxer_(muxer), warn_(o.warn ? o.warn : default_warn) {
    init_av();
    take_log();
    try {
      open(o);
    } catch (...) {
      cleanup(true);
      throw;
    }
  }
  ~AvWriter() override { cleanup(!finished_); }

  cv::Size coded_size() const override { return coded_; }

  // Frames are encoded on a thread of their own (pipe_), one behind the caller, so that
  // the caller renders the next frame meanwhile; an encoding error is thrown by a later
  // write() or by finish().
  void write(const cv::Mat& bgr) override {
    check_frame(bgr);
    if (finished_) fail(path_, "write after finish");
    pipe_->submit(bgr);
    ++frames_;
  }

  void finish() override {
    if (finished_) return;
    try {
      pipe_->close();
      check(avcodec_send_frame(enc_, nullptr), path_, "cannot flush the video encoder");
      drain();
      if (audio_) {
        audio_->pump(INFINITY);
        const double video = double(frames_) * rate_.den / rate_.num;
        const double sound = audio_->seconds();
        if (std::abs(video - sound) > double(rate_.den) / rate_.num) {
          char buf[256];
          std::snprintf(buf, sizeof buf, "%s: the sound track (%.3f s) and the video (%lld frames, %.3f s) differ by "
                        "more than a frame", path_.c_str(), sound, (long long)frames_, video);
          warn_(buf);
        }
      }
      check(av_write_trailer(fmt_), path_, "cannot finish the file");
      check(close_io(), path_, "cannot close the file");
      finished_ = true;
    } catch (...) {
      cleanup(true);
      throw;
    }
  }

 private:
  // On pipe_'s thread: frame number encoded_ to the encoder and the muxer.
  void encode(const cv::Mat& bgr) {
    check(av_frame_make_writable(frame_.get()), path_, "out of memory");
    if (codec_ == Codec::Ffv1) {
      for (int y = 0; y < size_.height; ++y) {
        const uchar* s = bgr.ptr(y);
        uint8_t* d = frame_->data[0] + size_t(y) * size_t(frame_->linesize[0]);
        for (int x = 0; x < size_.width; ++x, s += 3, d += 4) d[0] = s[0], d[1] = s[1], d[2] = s[2], d[3] = 0;
      }
    } else {
      const cv::Mat* src = &bgr;
      if (coded_ != size_) {
        cv::copyMakeBorder(bgr, padded_, 0, coded_.height - size_.height, 0, coded_.width - size_.width,
                           cv::BORDER_REPLICATE);
        src = &padded_;
      }
      const uint8_t* planes[1] = {src->data};
      const int strides[1] = {int(src->step[0])};
      sws_scale(sws_, planes, strides, 0, coded_.height, frame_->data, frame_->linesize);
    }
    frame_->pts = encoded_;
    check(avcodec_send_frame(enc_, frame_.get()), path_, "cannot encode frame " + std::to_string(encoded_));
    ++encoded_;
    drain();
    if (audio_) audio_->pump(double(encoded_) * rate_.den / rate_.num);
  }

  void open(const VideoOptions& o) {
    validate_rate(path_, o.rate);
    rate_ = av_rate(o.rate);
    const char* muxer = muxer_;
    check(avformat_alloc_output_context2(&fmt_, nullptr, muxer, path_.c_str()), path_, "cannot set up the muxer");
    // The same frames make the same file (no random segment UID, date or muxer version), so
    // that a batch's shards and re-runs can be compared byte for byte.
    fmt_->flags |= AVFMT_FLAG_BITEXACT;

    const AVCodec* enc = codec_ == Codec::H264 ? avcodec_find_encoder_by_name("libx264")
                         : codec_ == Codec::Ffv1 ? avcodec_find_encoder(AV_CODEC_ID_FFV1)
                                                 : avcodec_find_encoder(AV_CODEC_ID_WRAPPED_AVFRAME);
    if (!enc) fail(path_, "this libav has no " + std::string(codec_ == Codec::H264 ? "libx264" : codec_ == Codec::Ffv1 ? "FFV1" : "wrapped_avframe") + " encoder");
    enc_ = avcodec_alloc_context3(enc);
    coded_ = size_;
    AVPixelFormat pix = codec_ == Codec::Raw ? AV_PIX_FMT_YUV444P : AV_PIX_FMT_BGR0;
    if (codec_ == Codec::H264) {
      pix = AV_PIX_FMT_YUV420P;
      coded_ = cv::Size(size_.width + (size_.width & 1), size_.height + (size_.height & 1));
      if (o.crf < 0 || o.crf > 51) fail(path_, "crf " + std::to_string(o.crf) + " is outside 0..51");
    }
    enc_->width = coded_.width;
    enc_->height = coded_.height;
    enc_->pix_fmt = pix;
    enc_->time_base = AVRational{rate_.den, rate_.num};
    enc_->framerate = rate_;
    enc_->sample_aspect_ratio = AVRational{1, 1};
    enc_->thread_count = o.threads;
    if (codec_ != Codec::Ffv1) {
      enc_->colorspace = AVCOL_SPC_SMPTE170M;
      enc_->color_range = AVCOL_RANGE_MPEG;
    }
    if (fmt_->oformat->flags & AVFMT_GLOBALHEADER) enc_->flags |= AV_CODEC_FLAG_GLOBAL_HEADER;

    AVDictionary* opts = nullptr;
    if (codec_ == Codec::H264) {
      av_dict_set(&opts, "preset", o.preset.c_str(), 0);
      av_dict_set(&opts, "crf", std::to_string(o.crf).c_str(), 0);
    } else if (codec_ == Codec::Ffv1) {
      av_dict_set(&opts, "level", "3", 0);
      av_dict_set(&opts, "slicecrc", "1", 0);
    }
    for (const auto& [k, v] : o.codec_options) av_dict_set(&opts, k.c_str(), v.c_str(), 0);
    int err = avcodec_open2(enc_, enc, &opts);
    std::string unknown;
    for (const AVDictionaryEntry* e = nullptr; (e = av_dict_get(opts, "", e, AV_DICT_IGNORE_SUFFIX));)
      unknown += std::string(unknown.empty() ? "" : ", ") + e->key;
    av_dict_free(&opts);
    if (err < 0) {
      std::string what = "cannot open the " + std::string(enc->name) + " encoder";
      if (codec_ == Codec::H264) what += " (preset " + o.preset + ", crf " + std::to_string(o.crf) + ")";
      check(err, path_, what);
    }
    if (!unknown.empty()) fail(path_, "unknown " + std::string(enc->name) + " encoder option(s): " + unknown);

    vst_ = avformat_new_stream(fmt_, nullptr);
    if (!vst_) fail(path_, "cannot add the video stream");
    check(avcodec_parameters_from_context(vst_->codecpar, enc_), path_, "cannot set video stream parameters");
    vst_->time_base = enc_->time_base;
    vst_->avg_frame_rate = rate_;
    vst_->r_frame_rate = rate_;

    frame_ = make_frame();
    frame_->format = pix;
    frame_->width = coded_.width;
    frame_->height = coded_.height;
    check(av_frame_get_buffer(frame_.get(), 0), path_, "out of memory");
    if (codec_ != Codec::Ffv1) {
      sws_ = sws_getContext(coded_.width, coded_.height, AV_PIX_FMT_BGR24, coded_.width, coded_.height, pix,
                            SWS_BILINEAR | SWS_ACCURATE_RND, nullptr, nullptr, nullptr);
      if (!sws_) fail(path_, "cannot set up the colour conversion");
      const int* bt601 = sws_getCoefficients(SWS_CS_ITU601);
      sws_setColorspaceDetails(sws_, bt601, 1, bt601, 0, 0, 1 << 16, 1 << 16);
    }
    pkt_ = make_packet();

    if (!o.audio.empty()) {
      try {
        audio_ = std::make_unique<AudioTrack>(o.audio, path_, fmt_, o.audio_bitrate);
      } catch (const VideoError& e) {
        fail(path_, std::string("sound track: ") + e.what());
      }
    }

    // Everything is checked: now create the file, or write into the caller's.
    if (o.fd >= 0) {
      fmt_->pb = open_fd_io(o.fd);
      if (!fmt_->pb) fail(path_, "out of memory");
      fmt_->flags |= AVFMT_FLAG_CUSTOM_IO;
      fd_io_ = true;
      if (!fmt_->pb->seekable && std::string(muxer) == "mp4")
        fail(path_, "MP4 needs a file it can seek in, not a pipe: use --kind ffv1, h264-mkv, ts or y4m to stream");
    } else {
      check(avio_open(&fmt_->pb, path_.c_str(), AVIO_FLAG_WRITE), path_, "cannot open for writing");
      file_created_ = true;
    }
    check(avformat_write_header(fmt_, nullptr), path_, "cannot write the header");
    pipe_ = std::make_unique<FramePipe>([this](const cv::Mat& bgr) { encode(bgr); });
    // The muxer may change the stream time base; packets are rescaled to it.
  }

  void drain() {
    for (;;) {
      int err = avcodec_receive_packet(enc_, pkt_.get());
      if (err == AVERROR(EAGAIN) || err == AVERROR_EOF) return;
      check(err, path_, "cannot encode video");
      av_packet_rescale_ts(pkt_.get(), enc_->time_base, vst_->time_base);
      pkt_->stream_index = vst_->index;
      check(av_interleaved_write_frame(fmt_, pkt_.get()), path_, "cannot write video");
    }
  }

  // avio_closep for our own file; for the caller's descriptor, flush and free the context
  // (the descriptor stays open: it is the caller's).
  int close_io() {
    if (!fd_io_) return avio_closep(&fmt_->pb);
    avio_flush(fmt_->pb);
    const int err = fmt_->pb->error;
    av_freep(&fmt_->pb->buffer);
    avio_context_free(&fmt_->pb);
    return err;
  }

  void cleanup(bool remove_file) {
    pipe_.reset();  // its thread uses everything below
    audio_.reset();
    if (fmt_) {
      if (fmt_->pb) close_io();
      avformat_free_context(fmt_);
      fmt_ = nullptr;
    }
    avcodec_free_context(&enc_);
    sws_freeContext(sws_);
    sws_ = nullptr;
    if (remove_file && file_created_) {
      std::error_code ec;
      std::filesystem::remove(path_, ec);
      file_created_ = false;
    }
  }

  Codec codec_;
  const char* muxer_;
  std::function<void(const std::string&)> warn_;
  AVRational rate_{25, 1};
  cv::Size coded_;
  AVFormatContext* fmt_ = nullptr;
  AVCodecContext* enc_ = nullptr;
  AVStream* vst_ = nullptr;
  SwsContext* sws_ = nullptr;
  FramePtr frame_;
  PacketPtr pkt_;
  cv::Mat padded_;
  std::unique_ptr<AudioTrack> audio_;
  std::unique_ptr<FramePipe> pipe_;
  int64_t encoded_ = 0;  // frames given to the encoder (on pipe_'s thread)
  bool file_created_ = false, finished_ = false, fd_io_ = false;
};

std::unique_ptr<VideoWriter> open_h264(const std::string& p, cv::Size s, const VideoOptions& o) {
  return std::make_unique<AvWriter>(p, s, o, Codec::H264, "mp4");
}
std::unique_ptr<VideoWriter> open_ffv1(const std::string& p, cv::Size s, const VideoOptions& o) {
  return std::make_unique<AvWriter>(p, s, o, Codec::Ffv1, "matroska");
}
std::unique_ptr<VideoWriter> open_h264_mkv(const std::string& p, cv::Size s, const VideoOptions& o) {
  return std::make_unique<AvWriter>(p, s, o, Codec::H264, "matroska");
}
std::unique_ptr<VideoWriter> open_ts(const std::string& p, cv::Size s, const VideoOptions& o) {
  return std::make_unique<AvWriter>(p, s, o, Codec::H264, "mpegts");
}
std::unique_ptr<VideoWriter> open_y4m(const std::string& p, cv::Size s, const VideoOptions& o) {
  if (!o.audio.empty()) fail(p, "YUV4MPEG2 cannot carry a sound track (use mkv or ts)");
  return std::make_unique<AvWriter>(p, s, o, Codec::Raw, "yuv4mpegpipe");
}
std::unique_ptr<VideoWriter> open_png(const std::string& p, cv::Size s, const VideoOptions& o) {
  return open_image_sequence(p, s, o, false);
}
std::unique_ptr<VideoWriter> open_exr(const std::string& p, cv::Size s, const VideoOptions& o) {
  return open_image_sequence(p, s, o, true);
}

const VideoKind kKinds[] = {
    {"h264", ".mp4", "H.264 (libx264) in MP4, yuv420p (odd sizes padded to even)", true, false, open_h264},
    {"ffv1", ".mkv", "FFV1 in Matroska, lossless bgr0 (streams)", true, false, open_ffv1},
    {"h264-mkv", ".mkv", "H.264 (libx264) in Matroska, yuv420p (streams; by --kind, .mkv alone is ffv1)", true, false, open_h264_mkv},
    {"ts", ".ts", "H.264 (libx264) in MPEG-TS, yuv420p (streams)", true, false, open_ts},
    {"y4m", ".y4m", "raw YUV 4:4:4 in YUV4MPEG2 (streams)", false, false, open_y4m},
    {"png", ".png", "numbered 8-bit RGB PNG files", false, true, open_png},
    {"exr", ".exr", "numbered half-float linear RGB OpenEXR files", false, true, open_exr},
};

}  // namespace

void VideoWriter::check_frame(const cv::Mat& bgr) const {
  if (bgr.type() != CV_8UC3)
    throw VideoError(path_ + ": frame " + std::to_string(frames_) + " is not 8-bit BGR");
  if (bgr.size() != size_)
    throw VideoError(path_ + ": frame " + std::to_string(frames_) + " is " + std::to_string(bgr.cols) + "x" +
                     std::to_string(bgr.rows) + ", the video is " + std::to_string(size_.width) + "x" +
                     std::to_string(size_.height));
}

std::span<const VideoKind> video_kinds() { return kKinds; }

const VideoKind& video_kind(const std::string& path, const std::string& name) {
  std::string known;
  for (const auto& k : kKinds) {
    if (name.empty() ? lower_extension(path) == k.extension : name == k.name) return k;
    known += std::string(known.empty() ? "" : ", ") + k.name + " (" + k.extension + ")";
  }
  if (name.empty())
    throw VideoError(path + ": cannot tell the output kind from the extension; known kinds: " + known);
  throw VideoError(path + ": unknown output kind '" + name + "'; known kinds: " + known);
}

std::unique_ptr<VideoWriter> open_video(const std::string& path, cv::Size size, const VideoOptions& options) {
  if (size.width < 1 || size.height < 1 || size.width > 16384 || size.height > 16384)
    throw VideoError(path + ": invalid frame size " + std::to_string(size.width) + "x" + std::to_string(size.height));
  const VideoKind& k = video_kind(path, options.kind);
  return k.open(path, size, options);
}

}  // namespace feri::render
