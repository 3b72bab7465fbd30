#include "feri/wrinkle/evaluate.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <stdexcept>
#include <vector>

#include "feri/track/head_pose.h"
#include "feri/wrinkle/masks.h"
#include "feri/wrinkle/performer.h"
#include "render/composite.h"
#include "render/deform.h"
#include "render/video.h"

namespace feri {

double correlation(const Eigen::VectorXf& a, const Eigen::VectorXf& b) {
  const Eigen::ArrayXd x = a.cast<double>().array() - a.cast<double>().mean();
  const Eigen::ArrayXd y = b.cast<double>().array() - b.cast<double>().mean();
  const double d = std::sqrt((x * x).sum() * (y * y).sum());
  return d > 0 ? (x * y).sum() / d : 0.0;
}

double masked_ssim(const cv::Mat& a8, const cv::Mat& b8, const cv::Mat& mask) {
  cv::Mat a, b;
  a8.convertTo(a, CV_32F);
  b8.convertTo(b, CV_32F);
  const double c1 = 6.5025, c2 = 58.5225;
  cv::Mat ma, mb, saa, sbb, sab;
  const cv::Size k(11, 11);
  cv::GaussianBlur(a, ma, k, 1.5);
  cv::GaussianBlur(b, mb, k, 1.5);
  cv::GaussianBlur(a.mul(a), saa, k, 1.5);
  cv::GaussianBlur(b.mul(b), sbb, k, 1.5);
  cv::GaussianBlur(a.mul(b), sab, k, 1.5);
  saa -= ma.mul(ma);
  sbb -= mb.mul(mb);
  sab -= ma.mul(mb);
  cv::Mat num = (2 * ma.mul(mb) + c1).mul(2 * sab + c2);
  cv::Mat den = (ma.mul(ma) + mb.mul(mb) + c1).mul(saa + sbb + c2);
  cv::Mat s;
  cv::divide(num, den, s);
  return cv::mean(s, mask)[0];
}

double masked_psnr(const cv::Mat& a, const cv::Mat& b, const cv::Mat& mask) {
  const int n = cv::countNonZero(mask);
  if (n == 0) return 0;
  const double l2 = cv::norm(a, b, cv::NORM_L2SQR, mask);
  const double mse = l2 / n;
  return mse > 0 ? 10 * std::log10(255.0 * 255.0 / mse) : 99.0;
}

namespace {

std::string range_text(int64_t first, int64_t end) {
  return std::to_string(first) + ":" + (end < 0 ? std::string() : std::to_string(end));
}

}  // namespace

Evaluation evaluate(const std::string& video, std::shared_ptr<const WrinkleModel> model,
                    const render::LandmarkDetector& detector, const EvalOptions& o) {
  PerformerOptions po;
  po.max_frames = o.end;
  po.neutral = model->info.reference_frame;
  po.neutral_fallback = true;
  po.track_progress = o.track_progress;
  Performer perf = open_performer(video, detector, po);
  const Track& track = *perf.track;
  const int64_t end = o.end < 0 ? int64_t(track.frames.size()) : std::min<int64_t>(o.end, int64_t(track.frames.size()));
  if (o.first >= end)
    throw std::runtime_error(video + ": no frames in " + range_text(o.first, o.end) + " (the video has " +
                             std::to_string(track.frames.size()) + ")");
  fit_reference(perf, detector);
  const render::FaceModel& face = perf.face;
  render::Deformer deformer(face);
  render::Compositor comp(face, perf.reference, 0);
  render::Compositor wrinkled(face, perf.reference, 0);  // the same render with the wrinkles
  wrinkled.add_source_layer(make_wrinkle_source_layer(model, face, o.wrinkles));
  if (o.on_start) o.on_start();

  const std::vector<cv::Point2f>& nlm = track.frames[size_t(perf.neutral)].landmarks;
  fap::Resolver resolver(fap::Policy::Zero);
  std::vector<cv::Point2f> d;
  cv::Mat img, geo, wr, real, g0, g1, g2, w;
  Evaluation ev;
  const int64_t total = (end - o.first + o.every - 1) / o.every;
  const int64_t sample_step = std::max<int64_t>(1, total / std::max(1, o.samples));
  render::VideoReader vr(video);
  for (int64_t i = 0; i < end && vr.read(img); ++i) {
    if (i < o.first || (i - o.first) % o.every) continue;
    const TrackedFrame& tf = track.frames[size_t(i)];
    if (!tf.found || perf.faps[size_t(i)].mask.none()) continue;
    fap::Frame g = fap::expand_high_level(resolver.resolve(perf.faps[size_t(i)]));
    for (int k : {48, 49, 50}) g.v[size_t(k - 1)] = 0;  // compared in the neutral pose
    const Similarity s = fit_similarity(tf.landmarks, nlm, rigid_landmarks());
    const cv::Matx23d m(s.a, -s.b, s.tx, s.b, s.a, s.ty);
    cv::warpAffine(img, real, cv::Mat(m), img.size(), cv::INTER_LINEAR, cv::BORDER_REPLICATE);
    deformer.deform(g, d);
    comp.render(d, g, geo);
    wrinkled.render(d, g, wr);
    wrinkle_mask(mesh_curves(face.mesh, d), img.size(), {0, 0, img.cols, img.rows}, w);
    if (cv::countNonZero(w) == 0) continue;
    cv::cvtColor(real, g0, cv::COLOR_BGR2GRAY);
    cv::cvtColor(geo, g1, cv::COLOR_BGR2GRAY);
    cv::cvtColor(wr, g2, cv::COLOR_BGR2GRAY);
    const FrameScore f{i, masked_ssim(g0, g1, w), masked_ssim(g0, g2, w), masked_psnr(g0, g1, w), masked_psnr(g0, g2, w)};
    ev.mean.ssim_geometry += f.ssim_geometry;
    ev.mean.ssim_wrinkles += f.ssim_wrinkles;
    ev.mean.psnr_geometry += f.psnr_geometry;
    ev.mean.psnr_wrinkles += f.psnr_wrinkles;
    ev.better += f.ssim_wrinkles > f.ssim_geometry;
    if (ev.frames % sample_step == 0 && o.on_sample) o.on_sample(f, real, geo, wr);
    ++ev.frames;
    if (o.progress) o.progress(i + 1 - o.first, end - o.first);
  }
  if (ev.frames == 0)
    throw std::runtime_error(video + ": no evaluable frames (no face tracked) in " + range_text(o.first, o.end));
  const int n = ev.frames;
  ev.mean = {-1, ev.mean.ssim_geometry / n, ev.mean.ssim_wrinkles / n, ev.mean.psnr_geometry / n, ev.mean.psnr_wrinkles / n};
  return ev;
}

}  // namespace feri
