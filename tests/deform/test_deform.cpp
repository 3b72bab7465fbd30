// The shape-varying mechanism and the compositor on the real default face.
#include <gtest/gtest.h>

#include <cmath>
#include <optional>
#include <set>
#include <opencv2/imgproc.hpp>

#include "render/composite.h"
#include "render/deform.h"
#include "tests/render/default_face_photo.h"

using namespace feri::render;

namespace {

using fixtures::face;
using fixtures::photo;

fap::Frame frame_with(std::initializer_list<std::pair<int, double>> values) {
  fap::Frame f;
  for (auto [n, v] : values) f.set(n, v);
  return f;
}

// The default face's frame with `values` set, rendered: the deformed vertices and the picture.
struct Rendered {
  std::vector<cv::Point2f> pts;
  cv::Mat out;
};
Rendered render_with(std::initializer_list<std::pair<int, double>> values) {
  Compositor c(face(), photo());
  Deformer d(face());
  const fap::Frame f = frame_with(values);
  Rendered r{d.deform(f), {}};
  c.render(r.pts, f, r.out);
  return r;
}

int vertex(const char* fp) {
  int v = face().mesh.find_feature(fp);
  EXPECT_GE(v, 0) << fp;
  return v;
}

}  // namespace

TEST(Deform, IgnoredFapsAreTongueEarsThrustsAndPupils) {
  std::set<int> ignored;
  for (int n = 1; n <= fap::kNumFaps; ++n)
    if (Deformer::ignored(n)) ignored.insert(n);
  EXPECT_EQ(ignored, (std::set<int>{14, 16, 17, 27, 28, 29, 30, 43, 44, 45, 46, 47, 65, 66, 67, 68}));
}

TEST(Deform, NeutralFrameLeavesEveryVertexInPlace) {
  Deformer d(face());
  auto out = d.deform(fap::Frame{});
  ASSERT_EQ(out.size(), face().mesh.vertices.size());
  for (size_t i = 0; i < out.size(); ++i) EXPECT_EQ(out[i], face().mesh.vertices[i].p) << i;
}

TEST(Deform, OpenJawMovesTheChinDownByValueTimesMns) {
  Deformer d(face());
  const double x = 512;
  auto out = d.deform(frame_with({{3, x}}));
  const int chin = vertex("2.1");
  const cv::Point2f moved = out[size_t(chin)] - face().mesh.vertices[size_t(chin)].p;
  EXPECT_NEAR(moved.x, 0.0, 1e-4);
  EXPECT_NEAR(moved.y, x * face().fapu.mns, 1e-3);  // down in the image is +y
  // The jaw carries the lower lip (spec/fap-influence.tsv) but not the upper lip.
  EXPECT_NEAR(out[size_t(vertex("2.3"))].y - face().mesh.vertices[size_t(vertex("2.3"))].p.y, x * face().fapu.mns, 1e-3);
  EXPECT_EQ(out[size_t(vertex("2.2"))], face().mesh.vertices[size_t(vertex("2.2"))].p);
}

TEST(Deform, DirectionsFollowTheTable) {
  Deformer d(face());
  // stretch_l_cornerlip: the face's left is the image's right (+x).
  auto out = d.deform(frame_with({{6, 100}}));
  EXPECT_NEAR(out[size_t(vertex("2.4"))].x - face().mesh.vertices[size_t(vertex("2.4"))].p.x, 100 * face().fapu.mw, 1e-3);
  // raise_r_i_eyebrow: up is -y; 40 ENS units.
  out = d.deform(frame_with({{32, 40}}));
  EXPECT_NEAR(out[size_t(vertex("4.2"))].y - face().mesh.vertices[size_t(vertex("4.2"))].p.y, -40 * face().fapu.ens, 1e-3);
  // Two FAPs on one point add: open_jaw and shift_jaw on the chin.
  out = d.deform(frame_with({{3, 100}, {15, 50}}));
  cv::Point2f m = out[size_t(vertex("2.1"))] - face().mesh.vertices[size_t(vertex("2.1"))].p;
  EXPECT_NEAR(m.y, 100 * face().fapu.mns, 1e-3);
  EXPECT_NEAR(m.x, -50 * face().fapu.mw, 1e-3);  // shift_jaw positive is the face's right: image left
}

TEST(Deform, BorderNeverMovesAndPassiveVerticesFollowSmoothly) {
  Deformer d(face());
  // Inner and outer lip corners together, as real files send them.
  auto out = d.deform(frame_with({{3, 600}, {12, 200}, {13, 200}, {59, 200}, {60, 200}, {31, 200}, {49, 20000}, {50, 10000}}));
  const Mesh& mesh = face().mesh;
  double max_passive = 0;
  for (size_t i = 0; i < out.size(); ++i) {
    if (mesh.vertices[i].role == VertexRole::Border) {
      EXPECT_EQ(out[i], mesh.vertices[i].p) << i;
    }
    if (mesh.vertices[i].role == VertexRole::Passive) max_passive = std::max(max_passive, cv::norm(out[i] - mesh.vertices[i].p));
  }
  EXPECT_GT(max_passive, 0.5);                        // passive vertices do follow
  EXPECT_LT(max_passive, 0.25 * face().photo.height);  // and do not fly off
  // No skin triangle flips under a strong but plausible expression.
  for (const Triangle& t : mesh.triangles) {
    if (t.region != Region::Skin) continue;
    Mesh moved = mesh;
    for (size_t i = 0; i < out.size(); ++i) moved.vertices[i].p = out[i];
    EXPECT_GT(moved.signed_area2(t) * mesh.signed_area2(t), -1e-6)
        << "triangle " << t.v[0] << "," << t.v[1] << "," << t.v[2] << " (" << mesh.vertices[size_t(t.v[0])].fp << " "
        << mesh.vertices[size_t(t.v[1])].fp << " " << mesh.vertices[size_t(t.v[2])].fp << ")";
  }
}

// The skin at the eye corners' level is held to the bone (the canthal tendons): a brow
// raise lifts the brows and the skin above the eyes, and leaves the skin beside and below
// the outer eye corners still (the spline alone moved it up to half the raise).
TEST(Deform, BrowRaiseLeavesTheSkinBesideTheEyeCornersStill) {
  Deformer d(face());
  const auto out = d.deform(frame_with({{31, 150}, {32, 150}, {33, 150}, {34, 150}, {35, 150}, {36, 150}}));
  const Mesh& mesh = face().mesh;
  const double raise = 150 * face().fapu.ens;
  for (const char* fp : {"4.1", "4.2", "4.3", "4.4", "4.5", "4.6"}) {
    const size_t v = size_t(vertex(fp));
    EXPECT_NEAR(out[v].y - mesh.vertices[v].p.y, -raise, 1e-3) << fp;
  }
  const cv::Point2f a = mesh.vertices[size_t(vertex("3.7"))].p, b = mesh.vertices[size_t(vertex("3.8"))].p;
  const double iod = cv::norm(a - b);
  int beside = 0, above = 0;
  for (size_t i = 0; i < out.size(); ++i) {
    if (mesh.vertices[i].role != VertexRole::Passive) continue;
    const cv::Point2f p = mesh.vertices[i].p;
    const double line = a.y + (b.y - a.y) * (p.x - a.x) / (b.x - a.x);
    const double near_corner = std::min(cv::norm(p - a), cv::norm(p - b));
    if (p.y >= line && near_corner < 0.25 * iod) {
      EXPECT_LT(cv::norm(out[i] - p), 0.02 * raise) << "vertex " << i << " beside an eye corner";
      ++beside;
    }
    // The skin just under the brows still goes up with them.
    if (p.y < line - 0.6 * (line - mesh.vertices[size_t(vertex("4.5"))].p.y) && near_corner < 0.4 * iod &&
        out[i].y - p.y < -0.3 * raise)
      ++above;
  }
  EXPECT_GE(beside, 2);
  EXPECT_GE(above, 2);
}

TEST(Deform, HeadRollTurnsTheEyeLine) {
  Deformer d(face());
  const double angle = 0.1;  // radians
  auto out = d.deform(frame_with({{50, angle / fap::Fapu::au}}));
  cv::Point2f a = out[size_t(vertex("3.7"))], b = out[size_t(vertex("3.8"))];
  cv::Point2f a0 = face().mesh.vertices[size_t(vertex("3.7"))].p, b0 = face().mesh.vertices[size_t(vertex("3.8"))].p;
  double before = std::atan2(a0.y - b0.y, a0.x - b0.x), after = std::atan2(a.y - b.y, a.x - b.x);
  // Roll to the face's right: counter-clockwise on screen, the eye line's angle decreases.
  EXPECT_NEAR(after - before, -angle, 0.02);
}

// FAP 49 head_yaw positive is "left" (spec/faps.tsv): the head turns to the face's own left,
// so its front (the nose tip, 9.3, the deepest vertex) moves towards the image's right (+x)
// relative to the outline beside the cheeks (depth 0), and the lips and eyes (in between)
// move less.
TEST(Deform, HeadYawPositiveTurnsTheNoseToTheImageRight) {
  Deformer d(face());
  const double angle = 0.1;  // radians
  auto out = d.deform(frame_with({{49, angle / fap::Fapu::au}}));
  auto dx = [&](const char* fp) { return out[size_t(vertex(fp))].x - face().mesh.vertices[size_t(vertex(fp))].p.x; };
  const double iod = face().fit.iod_px;
  EXPECT_GT(dx("9.3") - dx("2.13"), 0.05 * iod);
  EXPECT_GT(dx("9.3"), dx("3.7"));
  EXPECT_GT(dx("9.3"), dx("8.1"));
  EXPECT_NEAR(dx("2.13"), 0, 0.01 * iod);  // on the outline beside the cheek: depth 0
  EXPECT_GT(dx("2.1"), 0.02 * iod);         // the chin, in front, turns with the face
  // Negative yaw mirrors it; pitch down (48) moves the nose tip down (+y).
  EXPECT_LT(d.deform(frame_with({{49, -angle / fap::Fapu::au}}))[size_t(vertex("9.3"))].x - face().mesh.vertices[size_t(vertex("9.3"))].p.x, -0.05 * iod);
  EXPECT_GT(d.deform(frame_with({{48, angle / fap::Fapu::au}}))[size_t(vertex("9.3"))].y - face().mesh.vertices[size_t(vertex("9.3"))].p.y, 0.05 * iod);
}

// A nod carries the chin with the lips: the jaw line below the mouth is the chin's contour,
// in front (mesh template version 4). At depth 0, as the outline beside the cheeks, a nod
// of 0.1 rad moved it against the lower lip by 0.07 IOD: the jaw seemed to open.
TEST(Deform, HeadPitchCarriesTheChinWithTheLips) {
  Deformer d(face());
  const double iod = face().fit.iod_px;
  for (double angle : {0.1, -0.1}) {
    auto out = d.deform(frame_with({{48, angle / fap::Fapu::au}}));
    auto dy = [&](const char* fp) { return out[size_t(vertex(fp))].y - face().mesh.vertices[size_t(vertex(fp))].p.y; };
    EXPECT_GT(std::abs(dy("2.1")), 0.03 * iod) << angle;
    EXPECT_LT(std::abs(dy("2.1") - dy("8.2")), 0.03 * iod) << angle;
  }
}

TEST(Composite, AllFapsZeroGivesThePhotoExactly) {
  Compositor c(face(), photo());
  Deformer d(face());
  cv::Mat out;
  c.render(d.deform(fap::Frame{}), fap::Frame{}, out);
  ASSERT_EQ(out.size(), photo().size());
  EXPECT_EQ(cv::norm(out, photo(), cv::NORM_INF), 0.0);
}

TEST(Composite, OpenMouthShowsTheCavityNotSkin) {
  const auto [pts, out] = render_with({{3, 700}});
  // The middle of the opening: between the upper inner lip and the lowered lower inner lip.
  cv::Point2f top = pts[size_t(vertex("2.2"))], bottom = pts[size_t(vertex("2.3"))];
  ASSERT_GT(bottom.y - top.y, 8.f);
  cv::Point mid((top + bottom) * 0.5f);
  cv::Vec3b got = out.at<cv::Vec3b>(mid), skin = photo().at<cv::Vec3b>(mid);
  // The cavity is dark, much darker than the lip skin there in the photo.
  EXPECT_LT(got[0] + got[1] + got[2], 200) << "cavity " << got << " photo " << skin;
  EXPECT_LT(got[2] + 30, skin[2]);
}

// The mouth's inside follows each column's own opening: a mouth opened only at one side
// (the lower lip's right midpoint pulled down, the middle closed) shows it there, not the
// photo's stretched lip line, as a cavity faded with the middle's opening would. There the
// upper teeth show, as they do under a lip pulled down.
TEST(Composite, MouthOpenAtOneSideShowsTheInsideThere) {
  const auto [pts, out] = render_with({{11, -300}, {58, -300}});
  cv::Point2f top = pts[size_t(vertex("2.7"))], bottom = pts[size_t(vertex("2.9"))];
  ASSERT_GT(bottom.y - top.y, 6.f);
  ASSERT_LT(pts[size_t(vertex("2.3"))].y - pts[size_t(vertex("2.2"))].y, 3.f);  // the middle stays closed
  cv::Point mid((top + bottom) * 0.5f);
  cv::Vec3b got = out.at<cv::Vec3b>(mid), was = photo().at<cv::Vec3b>(mid);
  // Not the lip's red (in the photo red leads green there by about 100 levels).
  ASSERT_GT(was[2] - was[1], 60) << "photo " << was;
  EXPECT_LT(got[2] - got[1], 40) << "inside " << got << " photo " << was;
}

// The upper teeth hang from the head and the lower ones ride on the jaw: a jaw opened wide
// shows both rows, bright (teeth, not skin or the cavity), each near its own lip, with the
// dark cavity between them; between neighbouring teeth the picture darkens (the gaps).
TEST(Composite, WideOpenJawShowsBothRowsOfTeethAndTheCavity) {
  const auto [pts, out] = render_with({{3, 700}});
  const cv::Point2f top = pts[size_t(vertex("2.2"))], bottom = pts[size_t(vertex("2.3"))];
  const float h = bottom.y - top.y;
  ASSERT_GT(h, 12.f);
  // Per row of the middle column, from the upper inner lip to the lower: grey level and
  // how far red leads blue (skin and lips lead by 80 or more).
  cv::Mat grey;
  cv::cvtColor(out, grey, cv::COLOR_BGR2GRAY);
  auto brightest = [&](float from, float to) {
    int best = 0;
    for (int y = int(top.y + from * h); y <= int(top.y + to * h); ++y) best = std::max(best, int(grey.at<uchar>(y, int(top.x))));
    return best;
  };
  const int upper = brightest(0.05f, 0.4f), middle = brightest(0.45f, 0.55f), lower = brightest(0.6f, 0.95f);
  EXPECT_GT(upper, 120) << "upper teeth";
  EXPECT_GT(lower, 120) << "lower teeth";
  EXPECT_LT(middle, 60) << "cavity";
  const cv::Vec3b tooth = out.at<cv::Vec3b>(cv::Point(int(top.x), int(top.y + 0.15f * h)));
  EXPECT_LT(tooth[2] - tooth[0], 50) << "upper teeth " << tooth;
  // Along the row of the upper teeth, the gaps: a pixel darker than the teeth either side.
  const int y = int(top.y + 0.15f * h);
  int dips = 0;
  for (int x = int(top.x) - 12; x <= int(top.x) + 12; ++x) {
    int left = 0, right = 0;
    for (int k = 1; k <= 4; ++k) left = std::max(left, int(grey.at<uchar>(y, x - k))), right = std::max(right, int(grey.at<uchar>(y, x + k)));
    dips += int(grey.at<uchar>(y, x)) + 12 < std::min(left, right);
  }
  EXPECT_GT(dips, 0) << "no gaps between the teeth";
}

// Opening the jaw further moves the lower teeth down with it (about 0.85 of the chin's
// motion) and leaves the upper teeth where they are: their edges, found from the middle of
// the cavity as the first bright rows above and below it.
TEST(Composite, UpperTeethStayWithTheHeadLowerTeethMoveWithTheJaw) {
  auto edges = [&](double jaw, float& upper, float& lower, float& chin) {
    const auto [pts, out] = render_with({{3, jaw}});
    cv::Mat grey;
    cv::cvtColor(out, grey, cv::COLOR_BGR2GRAY);
    const cv::Point2f top = pts[size_t(vertex("2.2"))], bottom = pts[size_t(vertex("2.3"))];
    const int x = int(std::lround(top.x)), mid = int((top.y + bottom.y) / 2);
    ASSERT_LT(grey.at<uchar>(mid, x), 60);
    int u = mid, l = mid;
    while (u > top.y && grey.at<uchar>(u, x) < 100) --u;
    while (l < bottom.y && grey.at<uchar>(l, x) < 100) ++l;
    upper = float(u), lower = float(l), chin = pts[size_t(vertex("2.1"))].y;
  };
  float u1, l1, c1, u2, l2, c2;
  edges(600, u1, l1, c1);
  edges(900, u2, l2, c2);
  ASSERT_GT(c2 - c1, 5.f);
  EXPECT_NEAR(u2, u1, 1.f) << "the upper teeth moved";
  EXPECT_NEAR(l2 - l1, 0.85f * (c2 - c1), 1.5f) << "the lower teeth did not follow the jaw";
}

// Lips pressed past each other (the upper inner lip lowered below the raised lower one, the
// jaw closed) turn the mouth's triangles over: that is no opening.
TEST(Composite, LipsPressedPastEachOtherShowNoCavity) {
  Compositor c(face(), photo());
  Deformer d(face());
  fap::Frame f = frame_with({{4, 300}, {5, 300}});
  auto pts = d.deform(f);
  ASSERT_GT(pts[size_t(vertex("2.2"))].y - pts[size_t(vertex("2.3"))].y, 4.f);  // crossed
  cv::Mat with;
  c.render(pts, f, with);
  // The same frame without the cavity: the warp alone.
  Warper w;
  std::vector<Tri> tris;
  std::vector<cv::Point2f> rest;
  for (const Triangle& t : face().mesh.triangles) tris.push_back(t.v);
  for (const MeshVertex& v : face().mesh.vertices) rest.push_back(v.p);
  cv::Mat warped;
  w.warp(photo(), rest, pts, tris, warped);
  EXPECT_EQ(cv::norm(with, warped, cv::NORM_INF), 0.0);
}

TEST(Composite, ConstantPhotoStaysConstantWhenTheMouthStaysClosed) {
  cv::Mat flat(photo().size(), CV_8UC3, cv::Scalar(90, 140, 200));
  Compositor c(face(), flat);
  Deformer d(face());
  fap::Frame f = frame_with({{31, 300}, {32, 300}, {35, -100}, {49, 15000}, {50, 8000}});
  cv::Mat out;
  c.render(d.deform(f), f, out);
  EXPECT_EQ(cv::norm(out, flat, cv::NORM_INF), 0.0);
}

TEST(Composite, VisemeChangesTheMouthRegion) {
  Compositor c(face(), photo());
  Deformer d(face());
  fap::Frame f;
  f.mask.set(0);
  f.viseme = {10, 0, 63, 0};  // "A" (car), full weight
  fap::Frame g = fap::expand_high_level(f);
  cv::Mat out;
  c.render(d.deform(g), g, out);
  cv::Point2f m = face().mesh.vertices[size_t(vertex("2.2"))].p;
  cv::Rect mouth(int(m.x) - 20, int(m.y) - 10, 40, 30);
  EXPECT_GT(cv::norm(out(mouth), photo()(mouth), cv::NORM_L1) / mouth.area(), 10.0);
  cv::Rect forehead(int(m.x) - 20, 20, 40, 20);  // far from the mouth: unchanged
  EXPECT_EQ(cv::norm(out(forehead), photo()(forehead), cv::NORM_INF), 0.0);
}

TEST(Composite, ClosedLidsCoverThePupil) {
  Deformer d(face());
  Compositor c(face(), photo());
  fap::Frame f = frame_with({{19, 1024}, {20, 1024}});
  auto pts = d.deform(f);
  // close_t_l_eyelid = 1024 IRISD brings the upper lid middle down to the lower lid middle.
  EXPECT_NEAR(pts[size_t(vertex("3.1"))].y, face().mesh.vertices[size_t(vertex("3.3"))].p.y, 0.01);
  cv::Mat out;
  c.render(pts, f, out);
  for (const char* pupil : {"3.5", "3.6"}) {
    cv::Point p(face().feature_points.at(pupil));
    cv::Vec3b was = photo().at<cv::Vec3b>(p), now = out.at<cv::Vec3b>(p);
    // The dark pupil is replaced by lid skin, which is brighter.
    EXPECT_GT(int(now[2]), int(was[2]) + 25) << pupil << " was " << was << " now " << now;
  }
}


// Eyes turned to the image's right (FAPs 23/24): the place the iris left, on its left,
// shows sclera: brighter than the iris and near grey, neither a crescent of the photo's
// own iris nor skin. (The default face's narrow eyes behind glasses show no sclera of
// their own, and a colour read off the lids would be pink.)
TEST(Composite, TurnedEyesShowScleraWhereTheIrisWas) {
  const cv::Mat out = render_with({{23, 30000}, {24, 30000}}).out;
  const double eye_width = cv::norm(face().feature_points.at("3.7") - face().feature_points.at("3.11"));
  for (const char* pupil : {"3.5", "3.6"}) {
    const cv::Point2f p = face().feature_points.at(pupil);
    const cv::Point left(p + cv::Point2f(float(-0.17 * eye_width), 0));  // inside the iris at rest
    const cv::Vec3b was = photo().at<cv::Vec3b>(left), now = out.at<cv::Vec3b>(left);
    const int lo = std::min({now[0], now[1], now[2]}), hi = std::max({now[0], now[1], now[2]});
    EXPECT_GT(lo, std::max({was[0], was[1], was[2]}) + 30) << pupil << " was " << was << " now " << now;
    EXPECT_LT(hi - lo, hi / 4) << pupil << " not grey: " << now;
  }
}
