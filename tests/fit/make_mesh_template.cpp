// Writes spec/face-mesh-template.json: the one mesh topology every fitted face shares.
// Run once when the template's design changes (spec/face-mesh-template.md says how);
// its output is the data the fitter reads, checked by tests/fit.
//
//   make_mesh_template > spec/face-mesh-template.json
#include <cmath>
#include <cstdio>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "render/mesh_template.h"

using namespace feri::render;
using nlohmann::json;

namespace {

// The mean frontal iBUG-68 shape: dlib's landmarks on grace_hopper.jpg and franck_01829.jpg,
// each mapped so the eye centres sit at (-0.5, 0) and (0.5, 0), mirrored and averaged.
const double kMeanShape[68][2] = {
    {-1.1103, 0.1654}, {-1.0827, 0.4461}, {-1.0423, 0.7202}, {-0.9927, 0.9914},
    {-0.9147, 1.2648}, {-0.7703, 1.5066}, {-0.5589, 1.6916}, {-0.3007, 1.8184},
    {0.0000, 1.8545},  {0.3007, 1.8184},  {0.5589, 1.6916},  {0.7703, 1.5066},
    {0.9147, 1.2648},  {0.9927, 0.9914},  {1.0423, 0.7202},  {1.0827, 0.4461},
    {1.1103, 0.1654},  {-0.9419, -0.0946}, {-0.8372, -0.2919}, {-0.6320, -0.3929},
    {-0.4038, -0.3993}, {-0.1959, -0.3223}, {0.1959, -0.3223}, {0.4038, -0.3993},
    {0.6320, -0.3929}, {0.8372, -0.2919}, {0.9419, -0.0946}, {0.0000, -0.0810},
    {0.0000, 0.1094},  {0.0000, 0.2907},  {0.0000, 0.4866},  {-0.2253, 0.6654},
    {-0.1181, 0.6987}, {0.0000, 0.7339},  {0.1181, 0.6987},  {0.2253, 0.6654},
    {-0.6850, 0.0214}, {-0.5729, -0.0633}, {-0.4352, -0.0705}, {-0.2978, 0.0178},
    {-0.4335, 0.0411}, {-0.5756, 0.0534}, {0.2978, 0.0178},  {0.4352, -0.0705},
    {0.5729, -0.0633}, {0.6850, 0.0214},  {0.5756, 0.0534},  {0.4335, 0.0411},
    {-0.4223, 1.0814}, {-0.2636, 1.0220}, {-0.1168, 0.9860}, {0.0000, 1.0121},
    {0.1168, 0.9860},  {0.2636, 1.0220},  {0.4223, 1.0814},  {0.2670, 1.1792},
    {0.1216, 1.2130},  {0.0000, 1.2266},  {-0.1216, 1.2130}, {-0.2670, 1.1792},
    {-0.3613, 1.0832}, {-0.1191, 1.0793}, {0.0000, 1.0933},  {0.1191, 1.0793},
    {0.3613, 1.0832},  {0.1196, 1.0931},  {0.0000, 1.1072},  {-0.1196, 1.0931}};

// iBUG index -> MPEG-4 feature point (spec/reference notes; the face's left is image right).
const std::map<int, const char*> kLandmarkFp = {
    {8, "2.1"},   {62, "2.2"},  {66, "2.3"},  {64, "2.4"},  {60, "2.5"}, {63, "2.6"}, {61, "2.7"},
    {65, "2.8"},  {67, "2.9"},  {10, "2.11"}, {6, "2.12"},  {13, "2.13"}, {3, "2.14"},
    {45, "3.7"},  {36, "3.8"},  {46, "3.9"},  {41, "3.10"}, {42, "3.11"}, {39, "3.12"}, {44, "3.13"},
    {37, "3.14"}, {22, "4.1"},  {21, "4.2"},  {24, "4.3"},  {19, "4.4"},  {26, "4.5"}, {17, "4.6"},
    {51, "8.1"},  {57, "8.2"},  {54, "8.3"},  {48, "8.4"},  {53, "8.5"},  {49, "8.6"}, {56, "8.7"},
    {58, "8.8"},  {52, "8.9"},  {50, "8.10"}, {35, "9.1"},  {31, "9.2"},  {30, "9.3"}, {33, "9.15"},
    {28, "9.12"}};

constexpr int kArc = 9;           // forehead outline points between landmarks 16 and 0
constexpr double kArcTop = 1.35;  // hairline height above the eye line, in IODs

struct Builder {
  std::vector<TemplateVertex> v;
  int add(cv::Point2d p, const std::string& fp = "", int landmark = -1) {
    TemplateVertex t;
    t.p = p;
    t.fp = fp;
    t.role = fp.empty() ? VertexRole::Passive : VertexRole::Feature;
    t.landmark = landmark;
    v.push_back(t);
    return int(v.size()) - 1;
  }
  // A symmetric pair (face's left at +x first); returns the left one's index.
  int pair(cv::Point2d left, const std::string& fl = "", const std::string& fr = "") {
    int a = add(left, fl);
    add({-left.x, left.y}, fr);
    return a;
  }
};

double depth_of(cv::Point2d p) {
  // A rough head: an ellipsoid cap, 0 on the outline, 0.75 IOD at the front.
  const double e = 1 - std::pow(p.x / 1.15, 2) - std::pow((p.y - 0.35) / 1.65, 2);
  return e > 0 ? 0.75 * std::sqrt(e) : 0;
}

double cross(cv::Point2d o, cv::Point2d a, cv::Point2d b) { return (a - o).cross(b - o); }
bool crosses(cv::Point2d a, cv::Point2d b, cv::Point2d c, cv::Point2d d) {  // open segments ab, cd
  return cross(a, b, c) * cross(a, b, d) < 0 && cross(c, d, a) * cross(c, d, b) < 0;
}

// Makes every curve edge a triangulation edge by flipping the edges that cross it
// (Delaunay alone does not promise them).
void recover_edges(std::vector<Triangle>& tris, const std::vector<cv::Point2d>& p, const Curves& curves) {
  auto has_edge = [&](int a, int b) {
    for (const Triangle& t : tris)
      for (int k = 0; k < 3; ++k)
        if (std::minmax(t.v[k], t.v[(k + 1) % 3]) == std::minmax(a, b)) return true;
    return false;
  };
  for (const auto& [name, c] : curves)
    for (size_t k = 0; k < c.size(); ++k) {
      const int a = c[k], b = c[(k + 1) % c.size()];
      for (int guard = 0; !has_edge(a, b) && guard < 1000; ++guard) {
        bool flipped = false;
        for (size_t i = 0; i < tris.size() && !flipped; ++i)
          for (int e = 0; e < 3 && !flipped; ++e) {
            const int u = tris[i].v[e], w = tris[i].v[(e + 1) % 3], r = tris[i].v[(e + 2) % 3];
            if (!crosses(p[a], p[b], p[u], p[w])) continue;
            for (size_t j = 0; j < tris.size() && !flipped; ++j) {
              if (j == i) continue;
              int s = -1, shared = 0;
              for (int q : tris[j].v) {
                if (q == u || q == w) ++shared;
                else s = q;
              }
              if (shared != 2 || !crosses(p[r], p[s], p[u], p[w])) continue;  // not convex: try another
              tris[i].v = {r, s, u};
              tris[j].v = {r, s, w};
              flipped = true;
            }
          }
        if (!flipped) break;
      }
    }
}

// The vertices the stages below refer to by name.
struct Named {
  int lid31, lid32, lid33, lid34;        // the mid-lid feature points 3.1-3.4
  std::vector<int> above, below, beyond;  // the brow rings' vertices, by brow landmark
  int bridge, wing;                       // the face's left nose side and wing (right: + 1)
  std::vector<int> outline;               // ring 0: the jaw landmarks, then the forehead arc
  int inner_count = 0;                    // vertices before the outer rings
};

cv::Point2d mean_shape(int i) { return {kMeanShape[i][0], kMeanShape[i][1]}; }

// The landmarks and the mid-lid points between them.
void add_landmarks(Builder& b, Named& n) {
  for (int i = 0; i < 68; ++i) {
    auto it = kLandmarkFp.find(i);
    b.add(mean_shape(i), it == kLandmarkFp.end() ? "" : it->second, i);
  }
  auto lid = [&](int i, int j, const char* fp) {
    int k = b.add((mean_shape(i) + mean_shape(j)) / 2, fp);
    b.v[k].landmark_mean = {i, j};
    return k;
  };
  n.lid31 = lid(43, 44, "3.1"), n.lid32 = lid(37, 38, "3.2"), n.lid33 = lid(46, 47, "3.3"), n.lid34 = lid(40, 41, "3.4");
}

// Brow rings: the brow landmarks inside a closed curve of passive vertices: one beyond
// each end, one above and one below each inner brow landmark.
void add_brow_rings(Builder& b, Named& n) {
  n.above.assign(27, 0), n.below.assign(27, 0), n.beyond.assign(27, 0);
  for (int i = 17; i <= 26; ++i) {
    if (i == 17 || i == 21 || i == 22 || i == 26) {
      const int j = i == 17 ? 18 : i == 21 ? 20 : i == 22 ? 23 : 25;  // neighbour along the brow
      const cv::Point2d p = mean_shape(i), q = mean_shape(j);
      n.beyond[i] = b.add(p + (p - q) * (0.09 / cv::norm(p - q)));
      continue;
    }
    // Higher next to the inner tips, so that the ring edge from a tip to the vertex above
    // clears the inner brow landmark and no sliver folds when the brow rises.
    const double up = i == 20 || i == 23 ? 0.16 : 0.10;
    n.above[i] = b.add({kMeanShape[i][0], kMeanShape[i][1] - up});
    n.below[i] = b.add({kMeanShape[i][0], kMeanShape[i][1] + 0.11});
  }
}

// Nose sides and wings, cheeks, chin boss, then the passive fill: forehead, glabella,
// temples, cheeks, around the mouth, chin.
void add_fill(Builder& b, Named& n) {
  n.bridge = b.pair({0.17, 0.20}, "9.6", "9.7");
  n.wing = b.pair({0.32, 0.60}, "9.4", "9.5");
  b.pair({0.60, 0.36}, "5.3", "5.4");
  b.pair({0.62, 0.85}, "5.1", "5.2");
  b.add({0, 1.55}, "2.10");
  b.add({0, -0.28});
  b.add({0, -0.70});
  b.pair({0.40, -0.70});
  b.pair({0.75, -0.62});
  b.add({0, -1.05});
  b.pair({0.35, -1.02});
  b.pair({0.86, 0.10});
  b.pair({0.88, 0.55});
  b.pair({0.38, 0.30});
  b.pair({0.50, 0.84});
  b.pair({0.72, 1.20});
  b.pair({0.50, 1.33});
  b.pair({0.30, 1.52});
  b.add({0, 0.87});
  b.add({0, 1.38});
}

// The outline: jaw landmarks 0..16, then the forehead arc from the face's left temple
// (image right) over the hairline to its right temple. One spoke per outline vertex.
void add_outline(Builder& b, Named& n) {
  for (int i = 0; i <= 16; ++i) n.outline.push_back(i);
  const double cy = kMeanShape[16][1], a = kMeanShape[16][0], bb = kArcTop + cy;
  for (int k = 1; k <= kArc; ++k) {
    const double th = M_PI * k / (kArc + 1);
    const char* fp = k == 5 ? "11.1" : k == 3 ? "11.2" : k == 7 ? "11.3" : "";
    n.outline.push_back(b.add({a * std::cos(th), cy - bb * std::sin(th)}, fp));
  }
}

// Rings 1-3 of the outer band, one vertex per spoke and ring (ring 3 the border).
void add_outer_rings(Builder& b, const Named& n, MeshTemplate& t) {
  const int S = int(n.outline.size());
  t.num_spokes = S;
  t.ring_t = {0.3, 0.65};
  t.spoke_vertices.assign(S, {-1, -1, -1, -1});
  for (int s = 0; s < S; ++s) {
    t.spoke_vertices[s][0] = n.outline[s];
    b.v[n.outline[s]].spoke = s;
    b.v[n.outline[s]].ring = 0;
  }
  for (int r = 1; r <= 3; ++r)
    for (int s = 0; s < S; ++s) {
      int k = b.add({0, 0});
      b.v[k].spoke = s;
      b.v[k].ring = r;
      if (r == 3) b.v[k].role = VertexRole::Border;
      t.spoke_vertices[s][r] = k;
    }
}

// Canonical layout for the outer part: the face centred in a 5 x 6 IOD photo at 100 px/IOD.
struct Layout {
  cv::Point2d off{2.5, 2.5};
  double px = 100;
  cv::Size canvas{501, 601};
  cv::Point2f to_px(cv::Point2d p) const { return cv::Point2f((p + off) * px); }
  cv::Point2d from_px(cv::Point2f q) const { return cv::Point2d(q) / px - off; }
};

// The corner spokes, and the outer rings placed on the canonical layout; returns every
// vertex's pixel position there.
std::vector<cv::Point2f> place_outer(Builder& b, const Named& n, MeshTemplate& t, const Layout& L) {
  const int S = int(n.outline.size());
  const cv::Point2f centre = L.to_px({0, 0.5});
  const cv::Point2f corners[4] = {{0, 600}, {500, 600}, {500, 0}, {0, 0}};
  for (int c = 0; c < 4; ++c) {
    double best = 1e9;
    for (int s = 0; s < S; ++s) {
      cv::Point2f d1 = L.to_px(b.v[n.outline[s]].p) - centre, d2 = corners[c] - centre;
      double ang = std::abs(std::remainder(std::atan2(d1.y, d1.x) - std::atan2(d2.y, d2.x), 2 * M_PI));
      if (ang < best) best = ang, t.corner_spokes[c] = s;
    }
  }
  t.vertices = b.v;
  std::vector<cv::Point2f> pos(b.v.size());
  for (size_t i = 0; i < pos.size(); ++i) pos[i] = L.to_px(b.v[i].p);
  place_outer_vertices(t, pos, L.canvas);
  for (size_t i = n.inner_count; i < pos.size(); ++i) b.v[i].p = L.from_px(pos[i]);
  return pos;
}

// Mirrors: by position inside, by spoke outside (spoke s <-> 16 - s on the jaw, the arc reversed).
void set_mirrors(Builder& b, const Named& n, const MeshTemplate& t) {
  auto mirror_spoke = [&](int s) { return s <= 16 ? 16 - s : 17 + (kArc - 1 - (s - 17)); };
  for (int i = 0; i < int(b.v.size()); ++i) {
    if (b.v[i].spoke >= 0) {
      b.v[i].mirror = t.spoke_vertices[mirror_spoke(b.v[i].spoke)][b.v[i].ring];
      continue;
    }
    for (int j = 0; j < n.inner_count; ++j)
      if (std::abs(b.v[i].p.x + b.v[j].p.x) < 1e-6 && std::abs(b.v[i].p.y - b.v[j].p.y) < 1e-6) b.v[i].mirror = j;
  }
}

// Depth: the head cap plus the nose and lips in front, the eyes set back.
void set_depths(Builder& b, const Named& n) {
  for (int i = 0; i < n.inner_count; ++i) b.v[i].depth = b.v[i].spoke >= 0 ? 0 : depth_of(b.v[i].p);
  const std::map<int, double> bump = {{27, 0.08}, {28, 0.15}, {29, 0.22}, {30, 0.32}, {31, 0.12}, {32, 0.16},
                                      {33, 0.18}, {34, 0.16}, {35, 0.12}};
  for (auto [i, d] : bump) b.v[i].depth += d;
  b.v[n.bridge].depth += 0.06, b.v[n.bridge + 1].depth += 0.06, b.v[n.wing].depth += 0.05, b.v[n.wing + 1].depth += 0.05;
  for (int i = 36; i <= 47; ++i) b.v[i].depth -= 0.03;
  for (int i : {n.lid31, n.lid32, n.lid33, n.lid34}) b.v[i].depth -= 0.03;
  for (int i = 48; i <= 67; ++i) b.v[i].depth += 0.05;
  // The jaw line below the mouth is not the silhouette of the head's side but the chin's own
  // contour, in front: its depth rises from 0 at the jaw's angles (landmarks 4, 12) to
  // kChinDepth at the chin (8), a little behind the lower lip (0.69), so that a nod or a
  // turn carries the chin with the lips instead of sliding it against them; 0.65 is where
  // the anatomy puts it.
  constexpr double kChinDepth = 0.65;
  for (int i = 5; i <= 11; ++i) {
    const double s = b.v[i].p.x / b.v[4].p.x;
    b.v[i].depth = kChinDepth * (1 - s * s);
  }
}

// The seven curves.
void set_curves(const Named& n, MeshTemplate& t) {
  t.curves["outline"] = n.outline;
  auto brow = [&](int from, int to) {
    std::vector<int> c{n.beyond[from]};
    for (int i = from + 1; i < to; ++i) c.push_back(n.above[i]);
    c.push_back(n.beyond[to]);
    for (int i = to - 1; i > from; --i) c.push_back(n.below[i]);
    return c;
  };
  t.curves["brow_right"] = brow(17, 21);
  t.curves["brow_left"] = brow(22, 26);
  t.curves["eye_right"] = {36, 37, n.lid32, 38, 39, 40, n.lid34, 41};
  t.curves["eye_left"] = {42, 43, n.lid31, 44, 45, 46, n.lid33, 47};
  t.curves["nose"] = {27, n.bridge, n.wing, 35, 34, 33, 32, 31, n.wing + 1, n.bridge + 1};
  t.curves["mouth"] = {48, 49, 50, 51, 52, 53, 54, 55, 56, 57, 58, 59};
}

// What the triangulation stages share: the layout's pixels of every vertex (pos), the
// interior's own layout (lay: the mean shape with the mouth opened a little).
struct Triangulation {
  const Layout& L;
  const std::vector<cv::Point2f>& pos;
  std::vector<cv::Point2d> lay;
  MeshTemplate& t;
  // Appends tr counter-clockwise in the image (inner triangles by their layout positions).
  void add(Triangle tr) {
    auto& q = tr.v;
    cv::Point2f A = pos[q[0]], B = pos[q[1]], C = pos[q[2]];
    if (tr.region != Region::Background) A = L.to_px(lay[q[0]]), B = L.to_px(lay[q[1]]), C = L.to_px(lay[q[2]]);
    if ((B - A).cross(C - A) < 0) std::swap(q[1], q[2]);
    t.triangles.push_back(tr);
  }
  std::vector<cv::Point> poly16(const std::vector<int>& ids) const {
    std::vector<cv::Point> p;
    for (int i : ids) p.push_back(L.to_px(lay[i]) * 16);
    return p;
  }
};

// Interior triangles: Delaunay on a layout with the mouth opened a little, so the inner
// lips get triangles between them (the stored positions stay the mean shape); those
// inside the outline, with every curve an edge.
std::vector<Triangle> delaunay_interior(const Builder& b, const Named& n, Triangulation& T) {
  T.lay.resize(n.inner_count);
  for (int i = 0; i < n.inner_count; ++i) T.lay[i] = b.v[i].p;
  for (int i : {65, 66, 67}) T.lay[i].y += 0.05;
  for (int i : {55, 56, 57, 58, 59}) T.lay[i].y += 0.05;
  cv::Subdiv2D sub(cv::Rect(-1000, -1000, 3000, 3000));
  std::map<std::pair<int, int>, int> at;
  auto key = [](cv::Point2f q) { return std::pair<int, int>(int(std::lround(q.x * 16)), int(std::lround(q.y * 16))); };
  for (int i = 0; i < n.inner_count; ++i) {
    cv::Point2f q = T.L.to_px(T.lay[i]);
    sub.insert(q);
    at[key(q)] = i;
  }
  const std::vector<cv::Point> outline_poly = T.poly16(n.outline);
  std::vector<cv::Vec6f> tris;
  sub.getTriangleList(tris);
  std::vector<Triangle> interior;
  for (const cv::Vec6f& f : tris) {
    Triangle tr;
    bool ok = true;
    for (int k = 0; k < 3; ++k) {
      auto it = at.find(key({f[2 * k], f[2 * k + 1]}));
      if (it == at.end()) ok = false;
      else tr.v[k] = it->second;
    }
    if (!ok) continue;
    cv::Point2f c((f[0] + f[2] + f[4]) / 3 * 16, (f[1] + f[3] + f[5]) / 3 * 16);
    if (cv::pointPolygonTest(outline_poly, c, false) < 0) continue;
    interior.push_back(tr);
  }
  // The inner lips' polygon too, so that the mouth region is exactly its inside: Delaunay
  // alone may join the outer upper-lip vertices 49/53 to the lower inner lip, and the drawn
  // mouth opening would reach into the upper lip by the corners.
  Curves edges = T.t.curves;
  edges["inner_lips"] = {60, 61, 62, 63, 64, 65, 66, 67};
  recover_edges(interior, T.lay, edges);
  return interior;
}

// The interior triangles with their regions, then the outer band: two triangles per spoke
// pair and ring, split along the shorter diagonal.
void triangulate(const Builder& b, const Named& n, MeshTemplate& t, const Layout& L, const std::vector<cv::Point2f>& pos) {
  Triangulation T{L, pos, {}, t};
  std::vector<Triangle> interior = delaunay_interior(b, n, T);
  const auto mouth_poly = T.poly16({60, 61, 62, 63, 64, 65, 66, 67});
  const auto eye_r = T.poly16({36, 37, n.lid32, 38, 39, 40, n.lid34, 41});
  const auto eye_l = T.poly16({42, 43, n.lid31, 44, 45, 46, n.lid33, 47});
  for (Triangle& tr : interior) {
    cv::Point2f c = (L.to_px(T.lay[tr.v[0]]) + L.to_px(T.lay[tr.v[1]]) + L.to_px(T.lay[tr.v[2]])) * (16.f / 3);
    tr.region = cv::pointPolygonTest(mouth_poly, c, false) > 0 ? Region::MouthInterior
                : cv::pointPolygonTest(eye_l, c, false) > 0 ? Region::EyeLeft
                : cv::pointPolygonTest(eye_r, c, false) > 0 ? Region::EyeRight
                                                             : Region::Skin;
    T.add(tr);
  }
  const int S = t.num_spokes;
  for (int s = 0; s < S; ++s)
    for (int r = 0; r < 3; ++r) {
      const int s1 = (s + 1) % S;
      int a0 = t.spoke_vertices[s][r], a1 = t.spoke_vertices[s1][r], b0 = t.spoke_vertices[s][r + 1],
          b1 = t.spoke_vertices[s1][r + 1];
      Triangle x, y;
      x.region = y.region = Region::Background;
      if (cv::norm(pos[a0] - pos[b1]) < cv::norm(pos[a1] - pos[b0])) x.v = {a0, a1, b1}, y.v = {a0, b1, b0};
      else x.v = {a0, a1, b0}, y.v = {a1, b1, b0};
      T.add(x), T.add(y);
    }
}

json to_json(const MeshTemplate& t) {
  json j;
  j["format"] = "feri-face-mesh-template";
  j["name"] = t.name;
  j["version"] = t.version;
  j["units"] = "inter-ocular distance; eye centres at (-0.5, 0) and (0.5, 0); x right, y down (image)";
  j["spokes"] = t.num_spokes;
  j["ring_t"] = t.ring_t;
  j["corner_spokes"] = t.corner_spokes;
  j["vertices"] = json::array();
  auto r4 = [](double x) { return std::round(x * 1e4) / 1e4; };
  for (const TemplateVertex& v : t.vertices) {
    json o;
    o["x"] = r4(v.p.x);
    o["y"] = r4(v.p.y);
    o["role"] = role_name(v.role);
    if (!v.fp.empty()) o["fp"] = v.fp;
    if (v.landmark >= 0) o["landmark"] = v.landmark;
    if (!v.landmark_mean.empty()) o["landmark_mean"] = v.landmark_mean;
    o["depth"] = r4(v.depth);
    if (v.mirror >= 0) o["mirror"] = v.mirror;
    if (v.spoke >= 0) o["spoke"] = v.spoke, o["ring"] = v.ring;
    j["vertices"].push_back(o);
  }
  j["triangles"] = json::array();
  for (const Triangle& tr : t.triangles) j["triangles"].push_back({tr.v[0], tr.v[1], tr.v[2], region_name(tr.region)});
  j["curves"] = t.curves;
  return j;
}

// One vertex per line keeps diffs of the data file readable.
std::string format(const json& j) {
  std::string out = "{\n";
  bool first = true;
  for (auto it = j.begin(); it != j.end(); ++it) {
    out += first ? "" : ",\n";
    first = false;
    out += "  " + json(it.key()).dump() + ": ";
    if (it->is_array() && !it->empty() && it->front().is_structured()) {
      out += "[\n";
      for (size_t k = 0; k < it->size(); ++k) out += "    " + (*it)[k].dump() + (k + 1 < it->size() ? ",\n" : "\n");
      out += "  ]";
    } else if (it->is_object()) {
      out += "{\n";
      size_t k = 0;
      for (auto c = it->begin(); c != it->end(); ++c, ++k)
        out += "    " + json(c.key()).dump() + ": " + c->dump() + (k + 1 < it->size() ? ",\n" : "\n");
      out += "  }";
    } else {
      out += it->dump();
    }
  }
  return out + "\n}\n";
}

}  // namespace

int main() {
  Builder b;
  Named n;
  add_landmarks(b, n);
  add_brow_rings(b, n);
  add_fill(b, n);
  add_outline(b, n);
  n.inner_count = int(b.v.size());

  MeshTemplate t;
  t.name = "feri-face-mesh";
  t.version = 4;
  add_outer_rings(b, n, t);
  const Layout layout;
  const std::vector<cv::Point2f> pos = place_outer(b, n, t, layout);
  set_mirrors(b, n, t);
  set_depths(b, n);
  set_curves(n, t);
  triangulate(b, n, t, layout, pos);
  t.vertices = b.v;

  for (const std::string& p : check_mesh_template(t)) std::fprintf(stderr, "problem: %s\n", p.c_str());
  std::fprintf(stderr, "%zu vertices, %zu triangles\n", t.vertices.size(), t.triangles.size());
  std::cout << format(to_json(t));
}
