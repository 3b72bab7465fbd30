#include "render/mesh_template.h"

#include <cstdlib>
#include <fstream>
#include <mutex>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "render/data_paths.h"

namespace feri::render {
namespace fs = std::filesystem;
using nlohmann::json;

fs::path mesh_template_path() { return data::spec_file("face-mesh-template.json"); }

MeshTemplate load_mesh_template(const fs::path& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path.string() + ": cannot open the face-mesh template");
  MeshTemplate t;
  try {
    json j = json::parse(in);
    if (j.at("format") != "feri-face-mesh-template") throw std::runtime_error("not a feri face-mesh template");
    t.name = j.at("name");
    t.version = j.at("version");
    t.num_spokes = j.at("spokes");
    t.ring_t = j.at("ring_t").get<std::vector<double>>();
    t.corner_spokes = j.at("corner_spokes").get<std::array<int, 4>>();
    t.spoke_vertices.assign(t.num_spokes, {-1, -1, -1, -1});
    for (const json& v : j.at("vertices")) {
      TemplateVertex tv;
      tv.p = {v.at("x").get<double>(), v.at("y").get<double>()};
      tv.role = parse_role(v.at("role").get<std::string>());
      tv.fp = v.value("fp", "");
      tv.landmark = v.value("landmark", -1);
      tv.landmark_mean = v.value("landmark_mean", std::vector<int>{});
      tv.depth = v.value("depth", 0.0);
      tv.mirror = v.value("mirror", -1);
      tv.spoke = v.value("spoke", -1);
      tv.ring = v.value("ring", -1);
      if (tv.spoke >= 0) {
        if (tv.spoke >= t.num_spokes || tv.ring < 0 || tv.ring > 3) throw std::runtime_error("bad spoke or ring");
        t.spoke_vertices[tv.spoke][tv.ring] = int(t.vertices.size());
      }
      t.vertices.push_back(std::move(tv));
    }
    for (const json& tri : j.at("triangles")) {
      Triangle tr;
      tr.v = {tri.at(0).get<int>(), tri.at(1).get<int>(), tri.at(2).get<int>()};
      tr.region = parse_region(tri.at(3).get<std::string>());
      t.triangles.push_back(tr);
    }
    for (const auto& [name, list] : j.at("curves").items()) t.curves[name] = list.get<std::vector<int>>();
  } catch (const std::exception& e) {
    throw std::runtime_error(path.string() + ": malformed face-mesh template: " + e.what());
  }
  if (auto problems = check_mesh_template(t); !problems.empty())
    throw std::runtime_error(path.string() + ": invalid face-mesh template: " + problems.front());
  return t;
}

const MeshTemplate& mesh_template() {
  static std::once_flag once;
  static MeshTemplate t;
  std::call_once(once, [] { t = load_mesh_template(mesh_template_path()); });
  return t;
}

std::vector<std::string> check_mesh_template(const MeshTemplate& t) {
  std::vector<std::string> p;
  const int n = int(t.vertices.size());
  std::set<std::pair<int, int>> edges;
  for (size_t i = 0; i < t.triangles.size(); ++i) {
    const auto& v = t.triangles[i].v;
    for (int k = 0; k < 3; ++k) {
      if (v[k] < 0 || v[k] >= n) {
        p.push_back("triangle " + std::to_string(i) + " has a vertex index out of range");
        return p;
      }
      edges.insert(std::minmax(v[k], v[(k + 1) % 3]));
    }
    if (v[0] == v[1] || v[1] == v[2] || v[0] == v[2]) p.push_back("triangle " + std::to_string(i) + " repeats a vertex");
  }
  for (const char* name : kCurveNames) {
    auto it = t.curves.find(name);
    if (it == t.curves.end()) {
      p.push_back(std::string("curve ") + name + " is missing");
      continue;
    }
    const auto& c = it->second;
    for (size_t k = 0; k < c.size(); ++k) {
      int a = c[k], b = c[(k + 1) % c.size()];
      if (a < 0 || a >= n || b < 0 || b >= n) {
        p.push_back(std::string("curve ") + name + " has a vertex index out of range");
        break;
      }
      if (!edges.count(std::minmax(a, b)))
        p.push_back(std::string("curve ") + name + ": edge " + std::to_string(a) + "-" + std::to_string(b) +
                    " is not a mesh edge");
    }
  }
  std::set<int> landmarks;
  for (int i = 0; i < n; ++i) {
    const TemplateVertex& v = t.vertices[i];
    if (v.landmark >= kNumLandmarks || (v.landmark >= 0 && !landmarks.insert(v.landmark).second))
      p.push_back("vertex " + std::to_string(i) + ": bad or repeated landmark index");
    if (v.role == VertexRole::Feature && v.fp.empty()) p.push_back("vertex " + std::to_string(i) + ": feature without id");
    if (v.mirror >= n || (v.mirror >= 0 && t.vertices[v.mirror].mirror != i))
      p.push_back("vertex " + std::to_string(i) + ": mirror is not mutual");
    if ((v.role == VertexRole::Border) != (v.ring == 3)) p.push_back("vertex " + std::to_string(i) + ": border role needs ring 3");
  }
  if (landmarks.size() != size_t(kNumLandmarks)) p.push_back("not every landmark has a vertex");
  for (int s = 0; s < t.num_spokes; ++s)
    for (int r = 0; r < 4; ++r)
      if (t.spoke_vertices[s][r] < 0) p.push_back("spoke " + std::to_string(s) + " misses ring " + std::to_string(r));
  if (t.ring_t.size() != 2) p.push_back("ring_t needs two values");
  return p;
}

void place_outer_vertices(const MeshTemplate& t, std::vector<cv::Point2f>& pos, cv::Size image) {
  const float w = float(image.width - 1), h = float(image.height - 1);
  const cv::Point2f corner[4] = {{0, h}, {w, h}, {w, 0}, {0, 0}};  // BL, BR, TR, TL
  const int S = t.num_spokes;
  for (int c = 0; c < 4; ++c) {
    // Spokes from this corner's spoke up to the next corner's spoke share one image side.
    const int a = t.corner_spokes[c], b = t.corner_spokes[(c + 1) % 4];
    const int n = ((b - a) % S + S) % S;
    for (int k = 0; k < n; ++k) {
      const float f = float(k) / float(n);
      pos[t.spoke_vertices[(a + k) % S][3]] = corner[c] + f * (corner[(c + 1) % 4] - corner[c]);
    }
  }
  for (int s = 0; s < S; ++s) {
    const cv::Point2f o = pos[t.spoke_vertices[s][0]], b = pos[t.spoke_vertices[s][3]];
    for (int r = 1; r <= 2; ++r) pos[t.spoke_vertices[s][r]] = o + float(t.ring_t[r - 1]) * (b - o);
  }
}

}  // namespace feri::render
