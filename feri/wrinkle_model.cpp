#include "feri/wrinkle_model.h"

#include <chrono>
#include <optional>
#include <opencv2/imgproc.hpp>
#include <cmath>
#include <cstring>
#include <ctime>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>

#include "render/fnv1a.h"
#include "render/json_numbers.h"

namespace feri {

// ---------------------------------------------------------------------------------------
// Prediction

void WrinkleModel::coefficients(const fap::Frame& expanded, float* out, std::vector<float>& scratch) const {
  float x[kFapDims];
  norm.apply(fap_vector(expanded), x);
  svr.predict(x, out, scratch);
}

void WrinkleModel::rebuild(const float* c, cv::Mat& R) const {
  R.create(canonical, CV_32F);
  R.setTo(1.0f);
  const Eigen::Map<const Eigen::VectorXf> cv(c, components());
  const Eigen::VectorXf v = mean + basis * cv;
  float* r = R.ptr<float>(0);
  for (size_t i = 0; i < pixels.size(); ++i) r[pixels[i]] = v(Eigen::Index(i));
}

cv::Mat WrinkleModel::predict_ratio(const fap::Frame& expanded) const {
  std::vector<float> c(static_cast<size_t>(components())), scratch;
  coefficients(expanded, c.data(), scratch);
  cv::Mat R;
  rebuild(c.data(), R);
  return R;
}

Eigen::VectorXf WrinkleModel::vectorise(const cv::Mat& R) const {
  Eigen::VectorXf v(Eigen::Index(pixels.size()));
  const float* r = R.ptr<float>(0);
  for (size_t i = 0; i < pixels.size(); ++i) v(Eigen::Index(i)) = r[pixels[i]];
  return v;
}

double correlation(const Eigen::VectorXf& a, const Eigen::VectorXf& b) {
  const Eigen::ArrayXd x = a.cast<double>().array() - a.cast<double>().mean();
  const Eigen::ArrayXd y = b.cast<double>().array() - b.cast<double>().mean();
  const double d = std::sqrt((x * x).sum() * (y * y).sum());
  return d > 0 ? (x * y).sum() / d : 0.0;
}

// ---------------------------------------------------------------------------------------
// File format (spec/feri-model.md)

namespace {

constexpr char kMagic[8] = {'F', 'E', 'R', 'I', 'M', 'D', 'L', '\n'};

template <class T>
void put(std::string& s, const T& v) {
  s.append(reinterpret_cast<const char*>(&v), sizeof v);
}
template <class T>
void put_array(std::string& s, const T* p, size_t n) {
  s.append(reinterpret_cast<const char*>(p), n * sizeof(T));
}

struct Cursor {
  std::string_view b;
  size_t pos = 0;
  const std::string& name;
  [[noreturn]] void fail(const std::string& what) const { throw ModelError(name + ": " + what); }
  void need(size_t n, const char* what) const {
    if (b.size() - pos < n) fail(std::string("truncated model file (") + what + " ends past the end of the file)");
  }
  template <class T>
  T get(const char* what) {
    need(sizeof(T), what);
    T v;
    std::memcpy(&v, b.data() + pos, sizeof v);
    pos += sizeof v;
    return v;
  }
  // Before anything is allocated for a count read from the header: a header that declares
  // more than the data holds is a truncated file, not an allocation of its size.
  void fits(size_t n, size_t each, const char* what) const {
    if (n > (b.size() - pos) / each) fail(std::string("truncated model file (") + what + ")");
  }
  template <class T>
  void get_array(T* p, size_t n, const char* what) {
    fits(n, sizeof(T), what);
    if (n == 0) return;  // p may be null (an empty vector's data()), which memcpy must not get
    std::memcpy(p, b.data() + pos, n * sizeof(T));
    pos += n * sizeof(T);
  }
};

std::string now_iso() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

}  // namespace

uint64_t model_checksum(std::string_view bytes) { return render::fnv1a64(bytes); }

std::string serialise_model(const WrinkleModel& m) {
  using nlohmann::json;
  const int k = m.components();
  json h;
  h["format"] = "feri-model";
  h["version"] = kWrinkleModelVersion;
  h["canonical"] = {m.canonical.width, m.canonical.height};
  h["vertices"] = m.mesh.size();
  h["triangles"] = m.triangles.size();
  h["pixels"] = m.pixels.size();
  h["components"] = k;
  h["support_vectors"] = m.svr.sv.rows();
  h["fap_dims"] = m.svr.dims;
  h["fap_mean"] = std::vector<float>(m.norm.mean.begin(), m.norm.mean.end());
  h["fap_inv_std"] = std::vector<float>(m.norm.inv_std.begin(), m.norm.inv_std.end());
  json comps = json::array();
  for (const SvrComponent& c : m.svr.components)
    comps.push_back({{"C", c.params.C}, {"gamma", c.params.gamma}, {"epsilon", c.params.epsilon}, {"rho", c.rho},
                     {"y_mean", c.y_mean}, {"y_std", c.y_std}, {"support", c.sv.size()}, {"cv_rmse", c.cv_rmse},
                     {"train_rmse", c.train_rmse}});
  h["svr"] = comps;
  const WrinkleModelInfo& i = m.info;
  h["training"] = {{"source", i.source}, {"first_frame", i.first_frame}, {"end_frame", i.end_frame},
                   {"reference_frame", i.reference_frame}, {"frames", i.frames}, {"components", i.components},
                   {"explained_variance", i.explained}, {"cv_rmse", i.cv_rmse}, {"cv_relative", i.cv_relative},
                   {"pca_rmse_feri", i.pca_rmse_feri}, {"pca_rmse_eri", i.pca_rmse_eri}, {"alignment", i.alignment}, {"extraction", i.extraction}, {"seconds", i.seconds},
                   {"created", i.created}};
  const std::string header = h.dump();

  std::string blob;
  for (const cv::Point2f& p : m.mesh) {
    put(blob, p.x);
    put(blob, p.y);
  }
  for (const render::Tri& t : m.triangles) put_array(blob, t.data(), 3);
  put_array(blob, m.pixels.data(), m.pixels.size());
  put_array(blob, m.mean.data(), size_t(m.mean.size()));
  put_array(blob, m.basis.data(), size_t(m.basis.size()));  // column-major
  put_array(blob, m.variances.data(), size_t(m.variances.size()));
  put_array(blob, m.svr.sv.data(), size_t(m.svr.sv.size()));  // row-major
  for (const SvrComponent& c : m.svr.components) {
    put_array(blob, c.sv.data(), c.sv.size());
    put_array(blob, c.alpha.data(), c.alpha.size());
  }

  std::string out(kMagic, sizeof kMagic);
  put(out, uint32_t(kWrinkleModelVersion));
  put(out, uint64_t(header.size()));
  out += header;
  put(out, uint64_t(blob.size()));
  out += blob;
  put(out, model_checksum(out));
  return out;
}

WrinkleModel parse_model(std::string_view b, const std::string& name) {
  Cursor c{b, 0, name};
  if (b.size() < sizeof kMagic || std::memcmp(b.data(), kMagic, sizeof kMagic) != 0)
    c.fail("not a feri wrinkle model (wrong magic; expected a file written by `feri train`)");
  c.pos = sizeof kMagic;
  const uint32_t version = c.get<uint32_t>("version");
  if (version != uint32_t(kWrinkleModelVersion))
    c.fail("model file version " + std::to_string(version) + " is not supported (this feri reads version " +
           std::to_string(kWrinkleModelVersion) + ")");
  const uint64_t hl = c.get<uint64_t>("header length");
  c.need(hl, "header");
  const std::string_view htext = b.substr(c.pos, hl);
  c.pos += hl;
  const uint64_t bl = c.get<uint64_t>("data length");
  c.need(bl, "data");
  const size_t blob_start = c.pos;
  c.pos += bl;
  const uint64_t sum = c.get<uint64_t>("checksum");
  if (c.pos != b.size()) c.fail(std::to_string(b.size() - c.pos) + " unexpected bytes after the checksum");
  if (sum != model_checksum(b.substr(0, c.pos - sizeof sum))) c.fail("corrupted model file (checksum mismatch)");

  WrinkleModel m;
  try {
    using nlohmann::json;
    const json h = json::parse(htext);
    if (const auto x = render::json_float_out_of_range(h)) c.fail("header: " + render::number_out_of_range(*x));
    if (h.at("format") != "feri-model") c.fail("header format is not feri-model");
    m.canonical = {h.at("canonical").at(0).get<int>(), h.at("canonical").at(1).get<int>()};
    const size_t nv = h.at("vertices"), nt = h.at("triangles"), np = h.at("pixels");
    const int k = h.at("components"), dims = h.at("fap_dims");
    const Eigen::Index nsv = h.at("support_vectors").get<Eigen::Index>();
    if (m.canonical.width < 2 || m.canonical.height < 2 || m.canonical.area() > (1 << 24) || k < 1 || k > 4096 ||
        dims != kFapDims || np > size_t(m.canonical.area()) || nsv < 0)
      c.fail("inconsistent sizes in the header");
    const auto mean = h.at("fap_mean").get<std::vector<float>>(), inv = h.at("fap_inv_std").get<std::vector<float>>();
    if (mean.size() != size_t(kFapDims) || inv.size() != size_t(kFapDims)) c.fail("FAP normalisation must have 68 entries");
    std::copy(mean.begin(), mean.end(), m.norm.mean.begin());
    std::copy(inv.begin(), inv.end(), m.norm.inv_std.begin());
    const json& comps = h.at("svr");
    if (!comps.is_array() || comps.size() != size_t(k)) c.fail("the SVR list does not have one model per component");
    const json& t = h.at("training");
    WrinkleModelInfo& i = m.info;
    i.source = t.at("source");
    i.first_frame = t.at("first_frame");
    i.end_frame = t.at("end_frame");
    i.reference_frame = t.at("reference_frame");
    i.frames = t.at("frames");
    i.components = t.at("components");
    i.explained = t.at("explained_variance");
    i.cv_rmse = t.at("cv_rmse");
    i.cv_relative = t.at("cv_relative");
    i.pca_rmse_feri = t.at("pca_rmse_feri");
    i.pca_rmse_eri = t.at("pca_rmse_eri");
    i.alignment = t.value("alignment", "none");  // files written before the curve alignment
    if (i.alignment != "curves" && i.alignment != "none") c.fail("unknown FERI alignment '" + i.alignment + "'");
    i.extraction = t.value("extraction", 1);  // files written before the field
    i.seconds = t.at("seconds");
    i.created = t.at("created");

    Cursor d{b.substr(0, blob_start + bl), blob_start, name};
    d.fits(nv, 2 * sizeof(float), "mesh");
    m.mesh.resize(nv);
    for (cv::Point2f& p : m.mesh) {
      p.x = d.get<float>("mesh");
      p.y = d.get<float>("mesh");
    }
    d.fits(nt, sizeof(render::Tri), "triangles");
    m.triangles.resize(nt);
    for (render::Tri& tr : m.triangles) {
      d.get_array(tr.data(), 3, "triangles");
      for (int v : tr)
        if (v < 0 || size_t(v) >= nv) c.fail("a triangle's vertex index is out of range");
    }
    d.fits(np, sizeof(int), "pixels");
    m.pixels.resize(np);
    d.get_array(m.pixels.data(), np, "pixels");
    for (int p : m.pixels)
      if (p < 0 || p >= m.canonical.area()) c.fail("a pixel index is out of range");
    d.fits(np, sizeof(float), "mean FERI");
    m.mean.resize(Eigen::Index(np));
    d.get_array(m.mean.data(), np, "mean FERI");
    d.fits(np * size_t(k), sizeof(float), "eigen FERIs");
    m.basis.resize(Eigen::Index(np), k);
    d.get_array(m.basis.data(), np * size_t(k), "eigen FERIs");
    m.variances.resize(k);
    d.get_array(m.variances.data(), size_t(k), "variances");
    m.svr.dims = dims;
    d.fits(size_t(nsv), size_t(dims) * sizeof(float), "support vectors");
    m.svr.sv.resize(nsv, dims);
    d.get_array(m.svr.sv.data(), size_t(nsv) * size_t(dims), "support vectors");
    for (const json& cj : comps) {
      SvrComponent s;
      s.params = {cj.at("C"), cj.at("gamma"), cj.at("epsilon")};
      s.rho = cj.at("rho");
      s.y_mean = cj.at("y_mean");
      s.y_std = cj.at("y_std");
      s.cv_rmse = cj.at("cv_rmse");
      s.train_rmse = cj.at("train_rmse");
      const size_t ns = cj.at("support");
      if (ns > size_t(nsv)) c.fail("an SVR has more support vectors than the file holds");
      d.fits(ns, sizeof(int) + sizeof(float), "SVR support");
      s.sv.resize(ns);
      s.alpha.resize(ns);
      d.get_array(s.sv.data(), ns, "SVR support indices");
      d.get_array(s.alpha.data(), ns, "SVR coefficients");
      for (int v : s.sv)
        if (v < 0 || v >= nsv) c.fail("an SVR support index is out of range");
      m.svr.components.push_back(std::move(s));
    }
    if (d.pos != blob_start + bl) c.fail("the data section's length does not match the header");
  } catch (const nlohmann::json::exception& e) {
    c.fail(std::string("bad model header: ") + e.what());
  }
  return m;
}

WrinkleModel load_model(const std::filesystem::path& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw ModelError(path.string() + ": cannot open the wrinkle model");
  std::ostringstream ss;
  ss << f.rdbuf();
  return parse_model(ss.str(), path.string());
}

// ---------------------------------------------------------------------------------------
// Training

WrinkleTrainer::WrinkleTrainer(const cv::Mat& ref_bgr, const FeatureCurves& ref_curves, const render::Mesh& ref_mesh,
                               const TrainOptions& o)
    : opt_(o), ex_(ref_bgr, ref_curves, [&] {
        std::vector<cv::Point2f> v;
        for (const auto& mv : ref_mesh.vertices) v.push_back(mv.p);
        return v;
      }(), [&] {
        std::vector<render::Tri> t;
        for (const auto& tr : ref_mesh.triangles) t.push_back(tr.v);
        return t;
      }(), o.ratio) {
  for (const auto& tr : ref_mesh.triangles)
    if (tr.region == render::Region::Skin) skin_.push_back(tr.v);
  const cv::Mat& W = ex_.reference_masks().W;
  for (int y = 0; y < W.rows; ++y)
    for (int x = 0; x < W.cols; ++x)
      if (W.at<uchar>(y, x)) pixels_.push_back(y * W.cols + x);
  if (pixels_.empty()) throw std::invalid_argument("wrinkle model: the reference frame's wrinkle region is empty");
}

void WrinkleTrainer::add(const cv::Mat& bgr, const cv::Matx23d& to_ref, const FeatureCurves& curves,
                         std::span<const cv::Point2f> mesh, const fap::Frame& expanded) {
  auto vec = [&](const cv::Mat& R) {
    Eigen::VectorXf v(Eigen::Index(pixels_.size()));
    const float* r = R.ptr<float>(0);
    for (size_t i = 0; i < pixels_.size(); ++i) v(Eigen::Index(i)) = r[pixels_[i]];
    return v;
  };
  cv::Mat R;
  ex_.feri(bgr, to_ref, curves, R);
  feri_.push_back(vec(R));
  if (opt_.eri_baseline && !mesh.empty()) {
    ex_.eri(bgr, to_ref, mesh, R);
    eri_.push_back(vec(R));
  }
  x_.push_back(fap_vector(expanded));
}

WrinkleModel WrinkleTrainer::finish(const std::function<void(int, int)>& progress) {
  const auto t0 = std::chrono::steady_clock::now();
  const Eigen::Index n = Eigen::Index(feri_.size()), d = Eigen::Index(pixels_.size());
  if (n < 4) throw std::invalid_argument("wrinkle model: need at least 4 training frames, got " + std::to_string(n));
  Eigen::MatrixXf data(d, n);
  for (Eigen::Index j = 0; j < n; ++j) data.col(j) = feri_[size_t(j)];
  WrinkleModel m;
  const Pca pca = fit_pca(data, opt_.pca);
  const int k = pca.components();
  m.info.pca_rmse_feri = reconstruction_rmse(pca, data, k);
  if (eri_.size() == size_t(n)) {
    Eigen::MatrixXf e(d, n);
    for (Eigen::Index j = 0; j < n; ++j) e.col(j) = eri_[size_t(j)];
    PcaOptions po;
    po.components = k;
    const Pca pe = fit_pca(e, po);
    m.info.pca_rmse_eri = reconstruction_rmse(pe, e, k);
  }
  // Targets: the training FERIs' coefficients.
  const Eigen::MatrixXf coeffs = (pca.basis.transpose() * (data.colwise() - pca.mean)).transpose();  // n x k
  m.norm = FapNormaliser::fit(x_);
  Eigen::MatrixXf X(n, kFapDims);
  for (Eigen::Index j = 0; j < n; ++j) {
    float row[kFapDims];
    m.norm.apply(x_[size_t(j)], row);
    for (int q = 0; q < kFapDims; ++q) X(j, q) = row[q];
  }
  m.svr = train_svr_bank(X, coeffs, opt_.svr, progress);

  m.canonical = opt_.ratio.canonical;
  m.info.alignment = opt_.ratio.align ? "curves" : "none";
  m.mesh = ex_.canonical_mesh();
  m.triangles = skin_;
  m.pixels = pixels_;
  m.mean = pca.mean;
  m.basis = pca.basis;
  m.variances = pca.variances;
  m.info.frames = int(n);
  m.info.components = k;
  m.info.explained = pca.explained();
  double se = 0, sv = 0;
  for (const SvrComponent& c : m.svr.components) {
    se += c.cv_rmse * c.cv_rmse;
    sv += c.y_std * c.y_std;
  }
  m.info.cv_rmse = std::sqrt(se / k);
  m.info.cv_relative = sv > 0 ? std::sqrt(se / sv) : 0;
  m.info.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  m.info.created = now_iso();
  return m;
}

}  // namespace feri

// ---------------------------------------------------------------------------------------
// Training from a video

#include <cstdio>
#include <unistd.h>

#include "feri/track.h"
#include "render/data.h"
#include "render/deform.h"
#include "render/fit.h"
#include "render/video.h"

namespace feri {
namespace {

std::vector<cv::Point2f> vertices_of(const render::Mesh& m) {
  std::vector<cv::Point2f> v;
  for (const auto& mv : m.vertices) v.push_back(mv.p);
  return v;
}

}  // namespace

namespace {

// The frame of a FAP file nearest the neutral face: the least sum of |value| over its
// transmitted FAPs (the earliest on a tie). A tracked file's neutral frame is all zeros.
int64_t zero_frame(const std::vector<fap::Frame>& faps) {
  int64_t best = 0;
  double best_sum = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < faps.size(); ++i) {
    if (faps[i].mask.none()) continue;
    double sum = 0;
    for (int k = 1; k <= fap::kNumFaps; ++k)
      if (faps[i].has(k)) sum += std::abs(double(faps[i].value(k)));
    if (sum < best_sum) best_sum = sum, best = int64_t(i);
  }
  return best;
}

}  // namespace

VideoTrainResult train_from_video(const std::string& video, const render::LandmarkDetector& detector,
                                  const VideoTrainOptions& o) {
  using clock = std::chrono::steady_clock;
  VideoTrainResult res;
  std::vector<fap::Frame> faps;  // by frame index from 0
  std::optional<Track> track;
  std::optional<Encoded> enc;
  int64_t neutral = o.neutral;
  const int64_t want_end = o.end;
  if (o.fap_file.empty()) {
    const auto t0 = clock::now();
    TrackOptions to;
    to.max_frames = want_end < 0 ? -1 : want_end;
    if (o.progress) to.progress = [&](int64_t d, int64_t t) { o.progress("track", d, t); };
    track = track_video(video, detector, to);
    enc = encode_track(*track, neutral);
    neutral = enc->neutral;
    faps = enc->frames;
    res.track_seconds = std::chrono::duration<double>(clock::now() - t0).count();
  } else {
    fap::Reader r = fap::Reader::open(o.fap_file);
    fap::Frame f;
    while (r.next(f)) faps.push_back(f);
    if (neutral < 0) neutral = zero_frame(faps);
  }
  const auto t1 = clock::now();
  const int64_t end = want_end < 0 ? int64_t(faps.size()) : std::min<int64_t>(want_end, int64_t(faps.size()));
  if (o.first < 0 || o.first >= end)
    throw std::runtime_error(video + ": no training frames in " + std::to_string(o.first) + ":" + std::to_string(end) +
                             " (the video or FAP file has " + std::to_string(faps.size()) + " frames)");
  if (neutral >= int64_t(faps.size())) throw std::runtime_error(video + ": the neutral frame is past the end");

  // The neutral frame and the reference face fitted on it.
  cv::Mat ref;
  {
    render::VideoReader vr(video);
    cv::Mat img;
    for (int64_t i = 0; i <= neutral && vr.read(img); ++i)
      if (i == neutral) ref = img.clone();
    if (ref.empty()) throw std::runtime_error(video + ": cannot decode the neutral frame " + std::to_string(neutral));
  }
  render::Photo photo;
  photo.path = video;
  photo.width = ref.cols;
  photo.height = ref.rows;
  render::FaceModel face = render::fit_face(ref, photo, detector);
  if (enc) face.fapu = enc->fapu;
  const render::Deformer deformer(face);
  const std::vector<cv::Point2f> rest = vertices_of(face.mesh);
  const FeatureCurves ref_curves = track ? FeatureCurves(track->frames[size_t(neutral)].curves) : mesh_curves(face.mesh, rest);
  WrinkleTrainer trainer(ref, ref_curves, face.mesh, o.train);

  render::VideoReader vr(video);
  fap::Resolver resolver(fap::Policy::Zero);
  cv::Mat img;
  std::vector<cv::Point2f> mesh;
  for (int64_t i = 0; i < end && vr.read(img); ++i) {
    if (i < o.first) continue;
    const fap::Frame& raw = faps[size_t(i)];
    if (raw.mask.none()) continue;  // face lost
    fap::Frame g = fap::expand_high_level(resolver.resolve(raw));
    if (track) {
      const TrackedFrame& tf = track->frames[size_t(i)];
      if (!tf.found) continue;
      const cv::Matx23d to_ref =
          fit_similarity(tf.landmarks, track->frames[size_t(neutral)].landmarks, rigid_landmarks()).matrix();
      // The mesh for the rigid ERI: deformed in the reference pose, mapped back into the frame.
      fap::Frame pose_free = g;
      for (int k : {48, 49, 50}) pose_free.v[size_t(k - 1)] = 0;
      deformer.deform(pose_free, mesh);
      const cv::Matx23d back = invert(to_ref);
      for (cv::Point2f& p : mesh) p = apply(back, p);
      trainer.add(img, to_ref, FeatureCurves(tf.curves), mesh, g);
    } else {
      deformer.deform(g, mesh);
      const cv::Matx23d to_ref = fit_similarity(mesh, rest).matrix();
      trainer.add(img, to_ref, mesh_curves(face.mesh, mesh), mesh, g);
    }
    if (o.progress) o.progress("extract", i + 1 - o.first, end - o.first);
  }
  res.model = trainer.finish([&](int d, int t) {
    if (o.progress) o.progress("svr", d, t);
  });
  res.train_seconds = std::chrono::duration<double>(clock::now() - t1).count();
  WrinkleModelInfo& info = res.model.info;
  info.source = std::filesystem::path(video).filename().string();
  info.first_frame = o.first;
  info.end_frame = end;
  info.reference_frame = neutral;
  info.seconds = res.train_seconds;
  return res;
}

std::filesystem::path default_wrinkle_model_path() { return data::cache_dir() / "default-franck-0-950.feri"; }

std::shared_ptr<const WrinkleModel> default_wrinkle_model(const render::LandmarkDetector& detector,
                                                          const std::function<void(const std::string&)>& note) {
  const std::filesystem::path p = default_wrinkle_model_path();
  auto say = [&](const std::string& s) {
    if (note)
      note(s);
    else
      std::fprintf(stderr, "feri: %s\n", s.c_str());
  };
  if (std::filesystem::exists(p)) {
    try {
      auto m = std::make_shared<const WrinkleModel>(load_model(p));
      const bool aligned = VideoTrainOptions{}.train.ratio.align;
      if (m->info.alignment == (aligned ? "curves" : "none") && m->info.extraction == kFeriExtraction) return m;
      say("the cached default wrinkle model was extracted without today's FERI alignment; training it again");
    } catch (const ModelError& e) {
      say(std::string("the cached default wrinkle model is unusable (") + e.what() + "); training it again");
    }
  }
  const std::filesystem::path video = data::require(data::Item::FranckVideo);
  say("training the default wrinkle model on " + video.filename().string() + " frames 0-949 (once; cached in " +
      p.parent_path().string() + ") ...");
  VideoTrainOptions o;
  VideoTrainResult r = train_from_video(video.string(), detector, o);
  const std::string bytes = serialise_model(r.model);
  std::filesystem::create_directories(p.parent_path());
  const std::filesystem::path tmp = p.string() + ".part." + std::to_string(::getpid());
  {
    std::ofstream f(tmp, std::ios::binary);
    f.write(bytes.data(), std::streamsize(bytes.size()));
    if (!f) throw ModelError(tmp.string() + ": cannot write the default wrinkle model");
  }
  std::filesystem::rename(tmp, p);
  return std::make_shared<const WrinkleModel>(std::move(r.model));
}

}  // namespace feri
