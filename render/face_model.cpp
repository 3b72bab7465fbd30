#include "render/face_model.h"

#include <unistd.h>

#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <thread>

#include "render/fnv1a.h"
#include "render/json_numbers.h"

namespace feri::render {
namespace fs = std::filesystem;
using nlohmann::json;

const char* role_name(VertexRole r) {
  switch (r) {
    case VertexRole::Feature: return "feature";
    case VertexRole::Passive: return "passive";
    case VertexRole::Border: return "border";
  }
  return "?";
}
VertexRole parse_role(std::string_view n) {
  for (VertexRole r : {VertexRole::Feature, VertexRole::Passive, VertexRole::Border})
    if (n == role_name(r)) return r;
  throw std::invalid_argument("unknown vertex role \"" + std::string(n) + "\"");
}
const char* region_name(Region r) {
  switch (r) {
    case Region::Skin: return "skin";
    case Region::MouthInterior: return "mouth";
    case Region::EyeLeft: return "eye_left";
    case Region::EyeRight: return "eye_right";
    case Region::Background: return "background";
  }
  return "?";
}
Region parse_region(std::string_view n) {
  for (Region r : {Region::Skin, Region::MouthInterior, Region::EyeLeft, Region::EyeRight, Region::Background})
    if (n == region_name(r)) return r;
  throw std::invalid_argument("unknown triangle region \"" + std::string(n) + "\"");
}

int Mesh::find_feature(std::string_view id) const {
  for (size_t i = 0; i < vertices.size(); ++i)
    if (vertices[i].role == VertexRole::Feature && vertices[i].fp == id) return int(i);
  return -1;
}

double Mesh::signed_area2(const Triangle& t) const {
  const cv::Point2f a = vertices[t.v[0]].p, b = vertices[t.v[1]].p, c = vertices[t.v[2]].p;
  return double(b.x - a.x) * (c.y - a.y) - double(b.y - a.y) * (c.x - a.x);
}

fap::Vec3 image_to_face(cv::Point2f p, double depth) { return {double(p.x), -double(p.y), depth}; }
cv::Point2f face_to_image(const fap::Vec3& v) { return {float(v.x), float(-v.y)}; }

fap::FeaturePoints FaceModel::face_frame_points() const {
  fap::FeaturePoints out;
  for (const auto& [id, p] : feature_points) {
    const int v = mesh.find_feature(id);
    out[id] = image_to_face(p, v >= 0 ? mesh.vertices[v].depth : 0.0);
  }
  return out;
}

// The photo hash's start: FNV-1a's offset basis short of its last digit (14695981039346656037),
// as hash_file has always begun. Kept, so that the face models written so far still match
// their photos; the hash still notices a changed photo.
constexpr uint64_t kPhotoHashStart = 1469598103934665603ull;

std::string hash_file(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw FaceModelError(path.string() + ": cannot read the file to hash it");
  uint64_t h = kPhotoHashStart;
  char buf[1 << 16];
  while (in) {
    in.read(buf, sizeof buf);
    h = fnv1a64(std::string_view(buf, size_t(in.gcount())), h);
  }
  char s[40];
  std::snprintf(s, sizeof s, "fnv1a64:%016" PRIx64, h);
  return s;
}

namespace {

json pt(cv::Point2f p) {
  auto r = [](float x) { return std::round(double(x) * 1000) / 1000; };  // 1/1000 px is plenty
  return json::array({r(p.x), r(p.y)});
}
cv::Point2f get_pt(const json& j) {
  if (!j.is_array() || j.size() != 2) throw std::runtime_error("a point must be [x, y]");
  const double x = j.at(0).get<double>(), y = j.at(1).get<double>();
  if (!std::isfinite(x) || !std::isfinite(y)) throw std::runtime_error("a point is not finite");
  return {float(x), float(y)};
}

}  // namespace

std::string face_model_to_json(const FaceModel& m, const fs::path& json_path) {
  json j;
  j["format"] = "feri-face-model";
  j["version"] = kFaceModelVersion;
  fs::path rel = m.photo.path;
  std::error_code ec;
  const fs::path dir = fs::absolute(json_path, ec).parent_path();
  if (fs::path r = fs::proximate(fs::absolute(m.photo.path, ec), dir, ec); !ec && !r.empty()) rel = r;
  j["photo"] = {{"path", rel.generic_string()}, {"width", m.photo.width}, {"height", m.photo.height}, {"hash", m.photo.hash}};
  if (m.photo.frame >= 0) j["photo"]["frame"] = m.photo.frame;
  j["face_box"] = {m.face_box.x, m.face_box.y, m.face_box.width, m.face_box.height};
  j["landmarks"] = json::array();
  for (cv::Point2f p : m.landmarks) j["landmarks"].push_back(pt(p));
  j["feature_points"] = json::object();
  for (const auto& [id, p] : m.feature_points) j["feature_points"][id] = pt(p);
  j["fapu"] = {{"IRISD", m.fapu.irisd}, {"ES", m.fapu.es}, {"ENS", m.fapu.ens}, {"MNS", m.fapu.mns}, {"MW", m.fapu.mw}};
  json mesh;
  mesh["template"] = m.mesh.template_name;
  mesh["template_version"] = m.mesh.template_version;
  mesh["vertices"] = json::array();
  for (const MeshVertex& v : m.mesh.vertices) {
    json o = {{"p", pt(v.p)}, {"role", role_name(v.role)}, {"depth", std::round(double(v.depth) * 1000) / 1000}};
    if (!v.fp.empty()) o["fp"] = v.fp;
    if (v.landmark >= 0) o["landmark"] = v.landmark;
    mesh["vertices"].push_back(o);
  }
  mesh["triangles"] = json::array();
  for (const Triangle& t : m.mesh.triangles) mesh["triangles"].push_back({t.v[0], t.v[1], t.v[2], region_name(t.region)});
  mesh["curves"] = m.mesh.curves;
  j["mesh"] = mesh;
  const FitDiagnostics& f = m.fit;
  j["fit"] = {{"rms_landmark_px", f.rms_landmark_px}, {"rms_landmark_iod", f.rms_landmark_iod}, {"iod_px", f.iod_px},
              {"ceres_iterations", f.ceres_iterations}, {"initial_cost", f.initial_cost}, {"final_cost", f.final_cost},
              {"seconds", f.seconds}, {"yaw_deg", f.yaw_deg}, {"roll_deg", f.roll_deg}, {"warnings", f.warnings}};
  return j.dump(1) + "\n";
}

FaceModel face_model_from_json(const std::string& text, const fs::path& json_path, bool check_photo) {
  const std::string where = json_path.string() + ": ";
  FaceModel m;
  try {
    json j = json::parse(text);
    if (const auto x = json_float_out_of_range(j)) throw std::runtime_error(number_out_of_range(*x));
    if (!j.is_object() || j.value("format", "") != "feri-face-model") throw std::runtime_error("not a feri face model");
    const int version = j.at("version");
    if (version != kFaceModelVersion)
      throw std::runtime_error("face model version " + std::to_string(version) + " (this feri reads version " +
                               std::to_string(kFaceModelVersion) + ")");
    const json& ph = j.at("photo");
    fs::path p = ph.at("path").get<std::string>();
    if (p.is_relative()) p = fs::absolute(json_path).parent_path() / p;
    m.photo.path = p.lexically_normal();
    m.photo.width = ph.at("width");
    m.photo.height = ph.at("height");
    m.photo.hash = ph.at("hash");
    m.photo.frame = ph.value("frame", int64_t(-1));
    if (ph.contains("frame") && m.photo.frame < 0) throw std::runtime_error("photo frame must be 0 or more");
    if (m.photo.width <= 0 || m.photo.height <= 0) throw std::runtime_error("photo size must be positive");
    const json& fb = j.at("face_box");
    m.face_box = {fb.at(0), fb.at(1), fb.at(2), fb.at(3)};
    for (const json& l : j.at("landmarks")) m.landmarks.push_back(get_pt(l));
    if (m.landmarks.size() != size_t(kNumLandmarks))
      throw std::runtime_error("expected 68 landmarks, found " + std::to_string(m.landmarks.size()));
    for (const auto& [id, v] : j.at("feature_points").items()) m.feature_points[id] = get_pt(v);
    const json& fu = j.at("fapu");
    m.fapu.irisd = fu.at("IRISD");
    m.fapu.es = fu.at("ES");
    m.fapu.ens = fu.at("ENS");
    m.fapu.mns = fu.at("MNS");
    m.fapu.mw = fu.at("MW");
    for (double u : {m.fapu.irisd, m.fapu.es, m.fapu.ens, m.fapu.mns, m.fapu.mw})
      if (!(u > 0) || !std::isfinite(u)) throw std::runtime_error("FAPU must be positive");
    const json& mj = j.at("mesh");
    m.mesh.template_name = mj.at("template");
    m.mesh.template_version = mj.at("template_version");
    for (const json& v : mj.at("vertices")) {
      MeshVertex mv;
      mv.p = get_pt(v.at("p"));
      mv.role = parse_role(v.at("role").get<std::string>());
      mv.fp = v.value("fp", "");
      mv.landmark = v.value("landmark", -1);
      mv.depth = v.value("depth", 0.0f);
      if (mv.role == VertexRole::Feature && mv.fp.empty()) throw std::runtime_error("a feature vertex has no \"fp\"");
      if (mv.landmark < -1 || mv.landmark >= kNumLandmarks) throw std::runtime_error("landmark index out of range");
      m.mesh.vertices.push_back(std::move(mv));
    }
    const int n = int(m.mesh.vertices.size());
    for (const json& t : mj.at("triangles")) {
      Triangle tr;
      for (int k = 0; k < 3; ++k) {
        tr.v[k] = t.at(k);
        if (tr.v[k] < 0 || tr.v[k] >= n)
          throw std::runtime_error("triangle " + std::to_string(m.mesh.triangles.size()) + " has vertex index " +
                                   std::to_string(tr.v[k]) + " (mesh has " + std::to_string(n) + " vertices)");
      }
      tr.region = parse_region(t.at(3).get<std::string>());
      m.mesh.triangles.push_back(tr);
    }
    if (m.mesh.triangles.empty()) throw std::runtime_error("the mesh has no triangles");
    for (const auto& [name, list] : mj.at("curves").items()) {
      auto& c = m.mesh.curves[name];
      c = list.get<std::vector<int>>();
      for (int i : c)
        if (i < 0 || i >= n) throw std::runtime_error("curve " + name + " has vertex index " + std::to_string(i));
    }
    for (const char* name : kCurveNames)
      if (!m.mesh.curves.count(name)) throw std::runtime_error(std::string("curve ") + name + " is missing");
    if (const json* f = j.contains("fit") ? &j["fit"] : nullptr) {
      m.fit.rms_landmark_px = f->value("rms_landmark_px", 0.0);
      m.fit.rms_landmark_iod = f->value("rms_landmark_iod", 0.0);
      m.fit.iod_px = f->value("iod_px", 0.0);
      m.fit.ceres_iterations = f->value("ceres_iterations", 0);
      m.fit.initial_cost = f->value("initial_cost", 0.0);
      m.fit.final_cost = f->value("final_cost", 0.0);
      m.fit.seconds = f->value("seconds", 0.0);
      m.fit.yaw_deg = f->value("yaw_deg", 0.0);
      m.fit.roll_deg = f->value("roll_deg", 0.0);
      m.fit.warnings = f->value("warnings", std::vector<std::string>{});
    }
  } catch (const FaceModelError&) {
    throw;
  } catch (const std::exception& e) {
    throw FaceModelError(where + "not a valid face model: " + e.what());
  }
  if (check_photo) {
    std::error_code ec;
    if (!fs::is_regular_file(m.photo.path, ec))
      throw FaceModelError(where + "its photo " + m.photo.path.string() + " is missing");
    const std::string h = hash_file(m.photo.path);
    if (h != m.photo.hash)
      throw FaceModelError(where + "its photo " + m.photo.path.string() + " has changed since the fit (hash " + h +
                           ", the model says " + m.photo.hash + "); fit it again");
  }
  return m;
}

void save_face_model(const FaceModel& m, const fs::path& json_path) {
  const std::string text = face_model_to_json(m, json_path);
  // Unique per process and thread, as the cache's models are written by concurrent renders.
  fs::path tmp = json_path;
  tmp += ".tmp" + std::to_string(getpid()) + "-" + std::to_string(std::hash<std::thread::id>()(std::this_thread::get_id()));
  {
    std::ofstream out(tmp, std::ios::binary);
    out << text;
    if (!out.flush()) {
      std::error_code ec;
      fs::remove(tmp, ec);
      throw FaceModelError(json_path.string() + ": cannot write the face model");
    }
  }
  std::error_code ec;
  fs::rename(tmp, json_path, ec);
  if (ec) {
    fs::remove(tmp, ec);
    throw FaceModelError(json_path.string() + ": cannot write the face model: " + ec.message());
  }
}

FaceModel load_face_model(const fs::path& json_path, bool check_photo) {
  std::error_code ec;
  if (fs::is_directory(json_path, ec)) throw FaceModelError(json_path.string() + ": is a directory, not a face model");
  std::ifstream in(json_path, std::ios::binary);
  if (!in) throw FaceModelError(json_path.string() + ": cannot open the face model");
  std::stringstream ss;
  ss << in.rdbuf();
  return face_model_from_json(ss.str(), json_path, check_photo);
}

}  // namespace feri::render
