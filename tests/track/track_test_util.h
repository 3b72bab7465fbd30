// What the tracker's tests share: the feri command, temporary folders, correlations and the
// renderer's default face with its landmark vertices.
#pragma once

#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <numeric>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "feri/track/tracker.h"
#include "render/default_face.h"
#include "render/face_model.h"
#include "render/landmarks.h"

namespace track_test {

namespace fs = std::filesystem;


inline double correlation(const std::vector<double>& a, const std::vector<double>& b) {
  const double n = double(a.size());
  const double ma = std::accumulate(a.begin(), a.end(), 0.0) / n, mb = std::accumulate(b.begin(), b.end(), 0.0) / n;
  double sab = 0, saa = 0, sbb = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    sab += (a[i] - ma) * (b[i] - mb);
    saa += (a[i] - ma) * (a[i] - ma);
    sbb += (b[i] - mb) * (b[i] - mb);
  }
  return sab / std::sqrt(saa * sbb);
}

struct CmdResult {
  int status = -1;
  std::string output;  // stdout and stderr
};
inline CmdResult run(const std::string& args) {
  CmdResult r;
  std::string cmd = std::string(FERI_BIN) + " " + args + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return r;
  char buf[4096];
  size_t n;
  while ((n = fread(buf, 1, sizeof buf, p)) > 0) r.output.append(buf, n);
  int st = pclose(p);
  r.status = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return r;
}

// The `feri track` option for a rendered face (feri::kRenderPoseTolerance).
inline std::string render_pose_tolerance() {
  char buf[64];
  std::snprintf(buf, sizeof buf, "--pose-tolerance %g", feri::kRenderPoseTolerance);
  return buf;
}

inline fs::path temp_dir() {
  fs::path d = fs::temp_directory_path() / ("feri-test-track-" + std::to_string(::getpid()));
  fs::create_directories(d);
  return d;
}

// Files in a folder (hidden ones included): nothing half-written may be left behind.
inline std::set<std::string> listing(const fs::path& d) {
  std::set<std::string> s;
  for (const auto& e : fs::directory_iterator(d)) s.insert(e.path().filename().string());
  return s;
}

// A face (by default the default face, fitted once and cached) and, per dlib landmark, its
// mesh vertex (-1 for none): what the renderer moves where the tracker reads the landmarks.
struct RendererFace {
  feri::render::FaceModel face;
  std::vector<int> vertex = std::vector<int>(68, -1);
};
inline RendererFace renderer_face(feri::render::FaceModel face) {
  RendererFace r{std::move(face)};
  for (size_t i = 0; i < r.face.mesh.vertices.size(); ++i)
    if (r.face.mesh.vertices[i].landmark >= 0) r.vertex[size_t(r.face.mesh.vertices[i].landmark)] = int(i);
  return r;
}
inline RendererFace renderer_face() { return renderer_face(feri::render::default_face()); }


}  // namespace track_test
