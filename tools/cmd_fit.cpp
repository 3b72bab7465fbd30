// feri fit: fit the face mesh to one or more photos and write face models (JSON).
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>

#include "render/fit.h"
#include "tools/atomic_output.h"
#include "tools/commands.h"
#include "tools/photo_input.h"

namespace feri::tools {
namespace fs = std::filesystem;
namespace {

struct FitArgs {
  std::vector<std::string> photos;
  std::string output, debug, frame;
  int face = -1;
  bool largest = false, quiet = false;
};

void write_text(const std::string& path, const std::string& text) {
  AtomicOutput out(path);
  if (std::fwrite(text.data(), 1, text.size(), out.file()) != text.size()) throw Failure(path + ": write failed");
  out.commit();
}

void write_png(const std::string& path, const cv::Mat& img) {
  std::vector<uchar> buf;
  if (!cv::imencode(".png", img, buf)) throw Failure(path + ": cannot encode the PNG");
  AtomicOutput out(path);
  if (std::fwrite(buf.data(), 1, buf.size(), out.file()) != buf.size()) throw Failure(path + ": write failed");
  out.commit();
}

// With several photos (or a folder given), outputs go into the folder as <stem>.json.
std::string output_for(const std::string& out, const fs::path& photo, bool many, const char* ext) {
  if (!many) return out;
  return (fs::path(out) / photo.stem()).string() + ext;
}

}  // namespace

Action setup_fit(CLI::App& app) {
  auto a = std::make_shared<FitArgs>();
  app.add_option("photos", a->photos, "Photos of a frontal, neutral face (JPEG, PNG, TIFF, ...), or videos")->required();
  app.add_option("--frame", a->frame,
                 "For a video: the frame (0-based) to fit, or 'auto' (default): the neutral frame the tracker chooses");
  app.add_option("-o,--output", a->output, "Face model to write (JSON); a folder (ending in /) for several photos")
      ->required();
  app.add_option("--face", a->face, "When several faces are found: fit face N (0 = largest)")->check(CLI::NonNegativeNumber);
  app.add_flag("--largest", a->largest, "When several faces are found: fit the largest");
  app.add_option("--debug", a->debug, "Also draw the mesh, feature points and curves on the photo into this PNG (a folder for several photos)");
  app.add_flag("-q,--quiet", a->quiet, "Print only warnings and errors");
  return [a] {
    const auto t0 = std::chrono::steady_clock::now();
    std::error_code ec;
    const bool many = a->photos.size() > 1 || a->output.ends_with('/') || fs::is_directory(a->output, ec);
    if (many) {
      fs::create_directories(a->output, ec);
      if (!fs::is_directory(a->output, ec)) throw Failure(a->output + ": cannot create the output folder");
      if (!a->debug.empty()) {
        fs::create_directories(a->debug, ec);
        if (!fs::is_directory(a->debug, ec)) throw Failure(a->debug + ": cannot create the debug folder");
      }
    }
    render::FitOptions opt;
    if (a->face >= 0) opt.face = a->face;
    opt.largest = a->largest;

    // The face model records its photo's path, which render reads the photo from again.
    for (const std::string& photo : a->photos)
      if (photo == "-")
        throw Failure("-: fit needs the photo as a file, since the face model names it (render --photo - fits a photo "
                      "from standard input)", 2);
    // With the model on standard output, the report goes to standard error.
    std::FILE* report = a->output == "-" ? stderr : stdout;
    render::LandmarkDetector detector;  // the 100 MB model: loaded once for every photo
    const double load_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (!a->quiet) std::fprintf(report, "models loaded in %.2f s\n", load_s);
    int failed = 0;
    for (const std::string& photo : a->photos) {
      try {
        const PhotoInput in = read_photo_input(photo, a->frame, detector);
        const cv::Mat& bgr = in.bgr;
        const render::FaceModel m = render::fit_face(bgr, in.photo, detector, opt);
        const std::string out = output_for(a->output, photo, many, ".json");
        write_text(out, render::face_model_to_json(m, out));
        if (!a->debug.empty()) write_png(output_for(a->debug, photo, many, ".png"), render::draw_fit_overlay(bgr, m));
        const render::FitDiagnostics& f = m.fit;
        if (!a->quiet)
          std::fprintf(report,
              "%s%s -> %s: RMS landmark residual %.2f px (%.2f%% of IOD %.0f px), %d Ceres iterations, cost %.4g -> "
              "%.4g, fit %.3f s; FAPU ES0 %.1f ENS0 %.1f MNS0 %.1f MW0 %.1f IRISD0 %.1f px\n",
              photo.c_str(), in.photo.frame >= 0 ? (" frame " + std::to_string(in.photo.frame)).c_str() : "",
              out.c_str(), f.rms_landmark_px, 100 * f.rms_landmark_iod, f.iod_px, f.ceres_iterations,
              f.initial_cost, f.final_cost, f.seconds, m.fapu.es * 1024, m.fapu.ens * 1024, m.fapu.mns * 1024,
              m.fapu.mw * 1024, m.fapu.irisd * 1024);
        for (const std::string& w : f.warnings) std::fprintf(stderr, "feri: warning: %s: %s\n", photo.c_str(), w.c_str());
      } catch (const Failure&) {
        throw;
      } catch (const std::exception& e) {
        // ImageError, VideoError, TrackError, FitError and FaceModelError already name the file.
        std::fprintf(stderr, "feri: error: %s\n", e.what());
        ++failed;
      }
    }
    if (!a->quiet)
      std::fprintf(report, "total %.2f s\n", std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    return failed ? 1 : 0;
  };
}

}  // namespace feri::tools
