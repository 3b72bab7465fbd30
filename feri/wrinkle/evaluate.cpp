#include "feri/wrinkle/evaluate.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <opencv2/imgproc.hpp>
#include <stdexcept>
#include <vector>

#include "feri/track/head_pose.h"
#include "feri/track/landmark_geometry.h"
#include "feri/wrinkle/masks.h"
#include "feri/wrinkle/performer.h"
#include "feri/wrinkle/ratio_image.h"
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

double masked_l1(const cv::Mat& a, const cv::Mat& b, const cv::Mat& mask) {
  const int n = cv::countNonZero(mask);
  return n == 0 ? 0 : cv::norm(a, b, cv::NORM_L1, mask) / n;
}

RenderAlignment align_to_render(const render::LandmarkDetector& detector, const cv::Mat& real, const cv::Mat& render,
                                std::span<const cv::Point2f> real_known, std::span<const cv::Point2f> render_known) {
  RenderAlignment a;
  a.real = detector.stable_landmarks(real, render::face_box(real_known));
  a.render = detector.stable_landmarks(render, render::face_box(render_known));
  a.similarity = fit_similarity(a.real, a.render, rigid_landmarks());
  return a;
}

namespace {

std::string range_text(int64_t first, int64_t end) {
  return std::to_string(first) + ":" + (end < 0 ? std::string() : std::to_string(end));
}

// Mean distance of a's landmarks [first, last] mapped by s to b's, in % of b's inter-ocular
// distance.
double landmark_distance(const std::vector<cv::Point2f>& a, const Similarity& s, const std::vector<cv::Point2f>& b,
                         int first, int last) {
  double sum = 0;
  for (int k = first; k <= last; ++k) {
    const cv::Point2f d = s(a[size_t(k)]) - b[size_t(k)];
    sum += std::hypot(double(d.x), double(d.y));
  }
  return 100 * sum / double(last - first + 1) / inter_ocular(b);
}

// One frame: the real image aligned to the render and the scores (face-region measures of
// the render with the wrinkles).
struct Compared {
  FrameScore score;
  cv::Mat real;
};

Compared compare(const RenderAlignment& a, const cv::Mat& img, const cv::Mat& geo, const cv::Mat& wr, const CurvePoints& curves) {
  Compared c;
  FrameScore& f = c.score;
  const Similarity& s = a.similarity;
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  f.landmarks = a.real.empty() ? kNaN : landmark_distance(a.real, s, a.render, 0, int(a.real.size()) - 1);
  for (size_t r = 0; r < kNumLandmarkRegions; ++r)
    f.landmark_regions[r] =
        a.real.empty() ? kNaN : landmark_distance(a.real, s, a.render, kLandmarkRegions[r].first, kLandmarkRegions[r].last);
  cv::warpAffine(img, c.real, cv::Mat(s.matrix()), img.size(), cv::INTER_LINEAR, cv::BORDER_REPLICATE);
  const Masks m = make_masks(curves, img.size());
  cv::Mat g0, g1, g2;
  cv::cvtColor(c.real, g0, cv::COLOR_BGR2GRAY);
  cv::cvtColor(geo, g1, cv::COLOR_BGR2GRAY);
  cv::cvtColor(wr, g2, cv::COLOR_BGR2GRAY);
  f.face_ssim = masked_ssim(g0, g2, m.F);
  f.face_psnr = masked_psnr(g0, g2, m.F);
  f.face_l1 = masked_l1(g0, g2, m.F);
  f.ssim_geometry = masked_ssim(g0, g1, m.W);
  f.ssim_wrinkles = masked_ssim(g0, g2, m.W);
  f.psnr_geometry = masked_psnr(g0, g1, m.W);
  f.psnr_wrinkles = masked_psnr(g0, g2, m.W);
  return c;
}

RatioExtractor reference_extractor(const Performer& perf, const WrinkleModel& model) {
  RatioOptions ro;
  ro.canonical = model.canonical;
  ro.align = model.info.alignment == "curves";
  std::vector<cv::Point2f> v;
  for (const auto& mv : perf.face.mesh.vertices) v.push_back(mv.p);
  std::vector<render::Tri> t;
  for (const auto& tr : perf.face.mesh.triangles) t.push_back(tr.v);
  return RatioExtractor(perf.reference, perf.track->frames[size_t(perf.neutral)].curves, v, t, ro);
}

// The real frame's own ratio image, extracted as the model's training extracted them: through
// the render's mesh (d, the frame aligned to the render by to_render) or the curves.
void oracle_ratio(const RatioExtractor& ex, const WrinkleModel& model, EvalRatios which, const cv::Mat& img,
                  const TrackedFrame& tf, const std::vector<cv::Point2f>& neutral, const cv::Matx23d& to_render,
                  std::vector<cv::Point2f> d, cv::Mat& R) {
  if (model.info.alignment == "render") {
    const cv::Matx23d back = invert(to_render);
    for (cv::Point2f& p : d) p = apply(back, p);
    ex.eri(img, to_render, d, R);
  } else {
    ex.feri(img, fit_similarity(tf.landmarks, neutral, rigid_landmarks()).matrix(), tf.curves, R);
  }
  if (which != EvalRatios::Projected) return;
  const Eigen::VectorXf c = model.basis.transpose() * (model.vectorise(R) - model.mean);
  model.rebuild(c.data(), R);
}

FrameScore mean_of(const std::vector<FrameScore>& v) {
  FrameScore m;
  m.frame = -1;
  int lm = 0;
  for (const FrameScore& f : v) {
    if (!std::isnan(f.landmarks)) {
      m.landmarks += f.landmarks, ++lm;
      for (size_t r = 0; r < kNumLandmarkRegions; ++r) m.landmark_regions[r] += f.landmark_regions[r];
    }
    m.face_ssim += f.face_ssim, m.face_psnr += f.face_psnr, m.face_l1 += f.face_l1;
    m.ssim_geometry += f.ssim_geometry, m.ssim_wrinkles += f.ssim_wrinkles;
    m.psnr_geometry += f.psnr_geometry, m.psnr_wrinkles += f.psnr_wrinkles;
  }
  const double n = double(v.size());
  m.landmarks = lm ? m.landmarks / lm : std::numeric_limits<double>::quiet_NaN();
  for (double& d : m.landmark_regions) d = lm ? d / lm : std::numeric_limits<double>::quiet_NaN();
  m.face_ssim /= n, m.face_psnr /= n, m.face_l1 /= n;
  m.ssim_geometry /= n, m.ssim_wrinkles /= n, m.psnr_geometry /= n, m.psnr_wrinkles /= n;
  return m;
}

}  // namespace

Evaluation evaluate(const std::string& video, std::shared_ptr<const WrinkleModel> model,
                    const render::LandmarkDetector& detector, const EvalOptions& o) {
  PerformerOptions po;
  po.max_frames = o.end;
  po.neutral = model->info.reference_frame;
  po.neutral_fallback = true;
  po.track_progress = o.track_progress;
  po.pose_tolerance = o.pose_tolerance;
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
  std::optional<RatioExtractor> extractor;
  cv::Mat ratio;  // an oracle's, for the frame being rendered
  if (o.ratios == EvalRatios::Predicted) {
    wrinkled.add_source_layer(make_wrinkle_source_layer(model, face, o.wrinkles));
  } else {
    extractor.emplace(reference_extractor(perf, *model));
    auto layer = std::make_shared<WrinkleLayer>(model, face, o.wrinkles);
    wrinkled.add_source_layer([layer, &ratio](const cv::Mat& photo, cv::Mat& source, const fap::Frame&) {
      layer->apply_ratio_to_photo(photo, source, ratio);
    });
  }
  if (o.on_start) o.on_start();

  const std::vector<cv::Point2f>& nlm = track.frames[size_t(perf.neutral)].landmarks;
  fap::Resolver resolver(fap::Policy::Zero);
  std::vector<cv::Point2f> d;
  cv::Mat img, geo, wr;
  Evaluation ev;
  const int64_t total = (end - o.first + o.every - 1) / o.every;
  const int64_t sample_step = std::max<int64_t>(1, total / std::max(1, o.samples));
  render::VideoReader vr(video);
  for (int64_t i = 0; i < end && vr.read(img); ++i) {
    if (i < o.first || (i - o.first) % o.every) continue;
    const TrackedFrame& tf = track.frames[size_t(i)];
    if (!tf.found || perf.faps[size_t(i)].mask.none()) continue;
    fap::Frame g = fap::expand_high_level(resolver.resolve(perf.faps[size_t(i)]));
    if (!o.pose) {
      const fap::FapGroup& head = fap::fap_group(fap::kHeadGroup);
      for (int k = head.first; k <= head.last; ++k) g.v[size_t(k - 1)] = 0;
    }
    deformer.deform(g, d);
    comp.render(d, g, geo);
    // dlib's landmarks on both, started from the tracked ones and the mesh's.
    const RenderAlignment a = align_to_render(detector, img, geo, tf.landmarks, landmarks_of(face.mesh, d));
    if (extractor) oracle_ratio(*extractor, *model, o.ratios, img, tf, nlm, a.similarity.matrix(), d, ratio);
    wrinkled.render(d, g, wr);
    Compared c = compare(a, img, geo, wr, mesh_curves(face.mesh, d));
    c.score.frame = i;
    ev.scores.push_back(c.score);
    ev.better += c.score.ssim_wrinkles > c.score.ssim_geometry;
    ev.landmark_frames += !std::isnan(c.score.landmarks);
    if ((ev.frames() - 1) % sample_step == 0 && o.on_sample) o.on_sample(c.score, c.real, geo, wr);
    if (o.progress) o.progress(i + 1 - o.first, end - o.first);
  }
  if (ev.scores.empty())
    throw std::runtime_error(video + ": no evaluable frames (no face tracked) in " + range_text(o.first, o.end));
  ev.mean = mean_of(ev.scores);
  return ev;
}

}  // namespace feri
