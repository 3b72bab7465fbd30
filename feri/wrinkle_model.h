// The wrinkle model: what `feri train` learns from a performer video and `feri render
// --feri` applies to any face. The file format is spec/feri-model.md (versioned binary:
// JSON header + little-endian arrays + FNV-1a checksum).
#pragma once

#include <Eigen/Dense>
#include <filesystem>
#include <functional>
#include <memory>
#include <opencv2/core.hpp>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "fap/fap.h"
#include "feri/masks.h"
#include "feri/pca.h"
#include "feri/ratio_image.h"
#include "feri/svr.h"
#include "render/face_model.h"
#include "render/landmarks.h"

namespace feri {

constexpr int kWrinkleModelVersion = 1;
// The revision of the ratio-image extraction (feri/ratio_image.h) a model was trained with;
// a cached default model of another revision is trained again. 1: curves, frame resampled
// in the canonical frame, absolute dark guard; 2: curves and flow, one full-resolution
// sample, dark guard relative to the skin; 3: the frame pulled back onto the reference's
// pixels and low-passed there (1 canonical pixel), the flow steered by that same sampling.
constexpr int kFeriExtraction = 3;

// A model file that cannot be used: names the file and what is wrong.
struct ModelError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct WrinkleModelInfo {
  std::string source;              // the performer video (file name)
  int64_t first_frame = 0, end_frame = 0;  // the training frames [first, end)
  int64_t reference_frame = 0;     // the neutral frame
  int frames = 0;                  // frames used (with a face)
  int components = 0;
  double explained = 0;            // fraction of the FERI variance the components keep
  double cv_rmse = 0;              // cross-validated SVR error, RMS over components (coefficient units)
  double cv_relative = 0;          // the same over the RMS coefficient deviation
  double pca_rmse_feri = 0;        // PCA reconstruction RMS (ratio units) of the training FERIs
  double pca_rmse_eri = 0;         // the same for the rigid ERI baseline at the same k (0: not measured)
  std::string alignment = "curves";  // how the FERIs were aligned: "curves" or "none" (RatioOptions::align)
  int extraction = kFeriExtraction;  // the ratio-image extraction's revision (spec/feri-model.md)
  double seconds = 0;              // training wall time after tracking
  std::string created;             // ISO 8601 UTC
};

struct WrinkleModel {
  cv::Size canonical{kCanonicalWidth, kCanonicalHeight};
  std::vector<cv::Point2f> mesh;        // canonical mesh (template topology)
  std::vector<render::Tri> triangles;   // the template's skin triangles (used to map R)
  std::vector<int> pixels;              // canonical pixels (y * width + x) of the FERI vector: W of the reference
  Eigen::VectorXf mean;                 // pixels.size()
  Eigen::MatrixXf basis;                // pixels.size() x components
  Eigen::VectorXf variances;            // components
  FapNormaliser norm;
  SvrBank svr;
  WrinkleModelInfo info;

  int components() const { return int(basis.cols()); }
  // Eigen FERI coefficients predicted from a resolved, FAP 1/2-expanded frame.
  void coefficients(const fap::Frame& expanded, float* out, std::vector<float>& scratch) const;
  // R on the canonical image (CV_32F; 1 outside the vector's pixels).
  void rebuild(const float* coefficients, cv::Mat& R) const;
  cv::Mat predict_ratio(const fap::Frame& expanded) const;
  // A FERI image (canonical) as the model's vector / back.
  Eigen::VectorXf vectorise(const cv::Mat& R) const;
};

std::string serialise_model(const WrinkleModel& m);
// The checksum a model file ends with (FNV-1a 64), of every byte before it.
uint64_t model_checksum(std::string_view bytes);
// `name` names the file in errors. Throws ModelError for a wrong magic, an unknown version,
// a truncated or corrupted file (checksum), or inconsistent sizes.
WrinkleModel parse_model(std::string_view bytes, const std::string& name);
WrinkleModel load_model(const std::filesystem::path& path);

// ---------------------------------------------------------------------------------------
// Training

struct TrainOptions {
  RatioOptions ratio;
  PcaOptions pca;
  SvrSearch svr;
  bool eri_baseline = true;  // also extract the rigid ERIs and compare PCA errors
};

class WrinkleTrainer {
 public:
  // The reference (neutral) frame: image, its curves, and its fitted mesh (template topology).
  WrinkleTrainer(const cv::Mat& reference_bgr, const FeatureCurves& reference_curves, const render::Mesh& reference_mesh,
                 const TrainOptions& options = {});
  // One training frame: image, its similarity to the reference pose, its curves and mesh
  // (frame pixels; the mesh may be empty when eri_baseline is off) and its resolved,
  // FAP 1/2-expanded FAPs.
  void add(const cv::Mat& bgr, const cv::Matx23d& to_reference, const FeatureCurves& curves,
           std::span<const cv::Point2f> mesh, const fap::Frame& expanded);
  int frames() const { return int(feri_.size()); }
  const RatioExtractor& extractor() const { return ex_; }
  // PCA, cross-validated SVR; info's source/frames fields are the caller's to fill.
  WrinkleModel finish(const std::function<void(int, int)>& svr_progress = {});

 private:
  TrainOptions opt_;
  RatioExtractor ex_;
  std::vector<cv::Point2f> mesh_c_;
  std::vector<render::Tri> skin_;
  std::vector<int> pixels_;
  std::vector<Eigen::VectorXf> feri_, eri_;
  std::vector<FapVector> x_;
};

// Pearson correlation of two equally long vectors.
double correlation(const Eigen::VectorXf& a, const Eigen::VectorXf& b);

// ---------------------------------------------------------------------------------------
// Training from a performer video (what `feri train` runs)

struct VideoTrainOptions {
  int64_t first = 0, end = 950;    // frames [first, end); end < 0: to the end of the video
  std::string fap_file;            // empty: track the video (feri/track.h)
  int64_t neutral = -1;            // reference frame; < 0: the tracker's choice (with a FAP file: its frame nearest zero)
  TrainOptions train;
  // progress(stage, done, total): stage "track", "extract", "svr".
  std::function<void(const char*, int64_t, int64_t)> progress;
};

struct VideoTrainResult {
  WrinkleModel model;
  double track_seconds = 0;     // tracking (0 with a FAP file)
  double train_seconds = 0;     // everything after tracking: fit, decode, extraction, PCA, SVR
};

// Throws std::runtime_error subclasses naming the file on bad input.
VideoTrainResult train_from_video(const std::string& video, const render::LandmarkDetector& detector,
                                  const VideoTrainOptions& options);

// The default model: franck.mp4 frames 0-949, trained on first use and cached as
// data::cache_dir()/default-franck-0-950.feri. note() receives progress messages.
std::shared_ptr<const WrinkleModel> default_wrinkle_model(const render::LandmarkDetector& detector,
                                                          const std::function<void(const std::string&)>& note = {});
std::filesystem::path default_wrinkle_model_path();

}  // namespace feri
