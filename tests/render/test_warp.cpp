#include "render/bilinear.h"
#include "render/data_paths.h"
#include "render/warp.h"
#include "tests/render/test_mesh.h"

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <random>

using feri::render::Tri;
using feri::render::Warper;

namespace {

cv::Mat photo() {
  static cv::Mat img = cv::imread(feri::data::require(feri::data::Item::DefaultFace).string(), cv::IMREAD_COLOR);
  return img;
}

std::vector<cv::Point2f> transform_points(const cv::Mat& A, const std::vector<cv::Point2f>& pts) {
  std::vector<cv::Point2f> out;
  cv::transform(pts, out, A);
  return out;
}

// The paths that must give the scalar path's pixels (on a CPU without AVX2 both are SSE2).
const Warper::Path kVectorPaths[] = {Warper::Path::kSse2, Warper::Path::kBest};

int max_abs_diff(const cv::Mat& a, const cv::Mat& b, const cv::Mat& mask = cv::Mat()) {
  double mx = 0;
  cv::Mat d;
  cv::absdiff(a, b, d);
  std::vector<cv::Mat> planes;
  cv::split(d, planes);
  for (const auto& p : planes) {
    double m = 0;
    if (mask.empty())
      cv::minMaxLoc(p, nullptr, &m);
    else
      cv::minMaxLoc(p, nullptr, &m, nullptr, nullptr, mask);
    mx = std::max(mx, m);
  }
  return int(mx);
}

}  // namespace

TEST(Warp, PhotoIs512x600) {
  cv::Mat img = photo();
  ASSERT_FALSE(img.empty());
  EXPECT_EQ(img.cols, 512);
  EXPECT_EQ(img.rows, 600);
}

TEST(Warp, IdentityMeshReproducesPhotoExactly) {
  cv::Mat img = photo();
  auto mesh = feri::test::delaunay_mesh(img.size());
  ASSERT_GT(mesh.tris.size(), 200u);
  Warper w(2);
  cv::Mat out;
  w.warp(img, mesh.pts, mesh.pts, mesh.tris, out);
  EXPECT_EQ(cv::norm(img, out, cv::NORM_INF), 0);
  EXPECT_EQ(w.last_stats().triangles_warped, 0);
}

TEST(Warp, IdentityMapOnMovedMeshVerticesIsExact) {
  // Every triangle rasterised (vertices moved by an integer translation of the whole
  // mesh, mapped back by the same translation): still exact where the source is inside.
  cv::Mat img = photo();
  auto mesh = feri::test::delaunay_mesh(img.size());
  std::vector<cv::Point2f> dst = mesh.pts;
  for (auto& p : dst) p += cv::Point2f(3, -2);
  Warper w(2);
  cv::Mat out;
  w.warp(img, mesh.pts, dst, mesh.tris, out);
  EXPECT_GT(w.last_stats().triangles_warped, 200);
  cv::Mat shifted;
  cv::Mat A = (cv::Mat_<double>(2, 3) << 1, 0, 3, 0, 1, -2);
  cv::warpAffine(img, shifted, A, img.size(), cv::INTER_LINEAR, cv::BORDER_REPLICATE);
  cv::Rect inner(4, 1, img.cols - 8, img.rows - 6);
  EXPECT_EQ(cv::norm(out(inner), shifted(inner), cv::NORM_INF), 0);
}

TEST(Warp, ConstantPhotoStaysConstantUnderRandomDeformation) {
  cv::Size size(512, 600);
  auto mesh = feri::test::delaunay_mesh(size);
  Warper w(2);
  for (unsigned seed = 1; seed <= 20; ++seed) {
    cv::Mat img(size, CV_8UC3, cv::Scalar(37 + seed, 200 - seed, 255));
    // Large offsets fold the mesh; it must still stay constant.
    auto dst = feri::test::jitter(mesh, size, seed <= 10 ? 12.0f : 60.0f, seed);
    cv::Mat out;
    w.warp(img, mesh.pts, dst, mesh.tris, out);
    EXPECT_EQ(cv::norm(img, out, cv::NORM_INF), 0) << "seed " << seed;
  }
}

TEST(Warp, GlobalAffineMatchesWarpAffine) {
  // Dyadic coefficients and vertices on a 1/16 grid: the deformed vertices are exact, so
  // every triangle's map is the global one and the result must agree with warpAffine.
  cv::Mat img = photo();
  auto mesh = feri::test::delaunay_mesh(img.size());
  const double a = 1.125, b = 0.0625, c = -0.03125, d = 1.09375, cx = 255.5, cy = 299.5;
  cv::Mat fwd = (cv::Mat_<double>(2, 3) << a, b, cx - (a * cx + b * cy), c, d, cy - (c * cx + d * cy));
  auto dst = transform_points(fwd, mesh.pts);
  ASSERT_EQ(cv::countNonZero(feri::render::coverage(dst, mesh.tris, img.size()) != 1), 0);
  Warper w(2);
  cv::Mat out, ref;
  w.warp(img, mesh.pts, dst, mesh.tris, out);
  cv::warpAffine(img, ref, fwd, img.size(), cv::INTER_LINEAR, cv::BORDER_REPLICATE);
  EXPECT_LE(max_abs_diff(out, ref), 1);
}

TEST(Warp, RotationAgreesWithWarpAffineUpToSampleQuantisation) {
  // With vertices rounded to float, a pixel's source position may fall on the other side of
  // a 1/32-pixel quantisation step than warpAffine's: a handful of pixels on steep edges
  // differ by up to a 1/32 step of the local gradient; nearly all match within one level.
  cv::Mat img = photo();
  auto mesh = feri::test::delaunay_mesh(img.size());
  cv::Mat fwd = cv::getRotationMatrix2D(cv::Point2f(255.5f, 299.5f), 3.0, 1.1);
  auto dst = transform_points(fwd, mesh.pts);
  Warper w(2);
  cv::Mat out, ref, diff;
  w.warp(img, mesh.pts, dst, mesh.tris, out);
  cv::warpAffine(img, ref, fwd, img.size(), cv::INTER_LINEAR, cv::BORDER_REPLICATE);
  cv::absdiff(out, ref, diff);
  cv::Mat big = diff.reshape(1) > 1;
  EXPECT_LT(cv::countNonZero(big), int(img.total() / 1000));
  EXPECT_LE(max_abs_diff(out, ref), 12);
}

TEST(Warp, AgreesWithTheSharedBilinearSampler) {
  // Scaled by 2 about a source offset on the 1/32 grid: every source point is on the
  // warper's grid, so its fixed-point weights and render::sample_bilinear differ by rounding.
  cv::Mat img = photo();
  auto mesh = feri::test::delaunay_mesh(img.size());
  const cv::Point2f t(10.15625f, 20.28125f);  // source = dst / 2 + t
  std::vector<cv::Point2f> dst;
  for (const cv::Point2f& p : mesh.pts) dst.push_back((p - t) * 2.f);
  Warper w(2);
  cv::Mat out;
  w.warp(img, mesh.pts, dst, mesh.tris, out);
  const cv::Mat own = feri::render::coverage(dst, mesh.tris, img.size());
  int compared = 0, worst = 0;
  for (int y = 0; y < img.rows; ++y)
    for (int x = 0; x < img.cols; ++x) {
      if (!own.at<uchar>(y, x)) continue;
      const cv::Vec3b ref(feri::render::sample_bilinear<cv::Vec3b>(img, x / 2.f + t.x, y / 2.f + t.y));
      for (int k = 0; k < 3; ++k) worst = std::max(worst, std::abs(int(out.at<cv::Vec3b>(y, x)[k]) - int(ref[k])));
      ++compared;
    }
  EXPECT_GT(compared, int(img.total() / 2));
  EXPECT_LE(worst, 1);
}

TEST(Warp, SingleTriangleMatchesWarpAffine) {
  cv::Mat img = photo();
  std::vector<cv::Point2f> src = {{40, 30}, {480, 90}, {150, 570}};
  std::vector<cv::Point2f> dst = {{20.3f, 60.7f}, {470.2f, 40.1f}, {220.9f, 590.4f}};
  std::vector<Tri> tris = {{0, 1, 2}};
  Warper w(2);
  cv::Mat out, ref;
  w.warp(img, src, dst, tris, out);
  cv::Mat fwd = cv::getAffineTransform(src.data(), dst.data());
  cv::warpAffine(img, ref, fwd, img.size(), cv::INTER_LINEAR, cv::BORDER_REPLICATE);
  // Compare where the triangle owns the pixel; elsewhere the source is copied.
  cv::Mat own = feri::render::coverage(dst, tris, img.size());
  EXPECT_GT(cv::countNonZero(own), 100000);
  EXPECT_LE(max_abs_diff(out, ref, own), 1);
  cv::Mat outside = own == 0;
  EXPECT_EQ(max_abs_diff(out, img, outside), 0);
}

TEST(Warp, SharedEdgesBelongToExactlyOneTriangle) {
  cv::Size size(512, 600);
  auto mesh = feri::test::delaunay_mesh(size);
  for (unsigned seed = 1; seed <= 10; ++seed) {
    // Small jitter keeps the mesh unfolded; also vertices exactly on pixel centres.
    auto dst = feri::test::jitter(mesh, size, 5.0f, seed);
    if (seed % 2 == 0)
      for (auto& p : dst) p = cv::Point2f(std::round(p.x), std::round(p.y));
    cv::Mat cov = feri::render::coverage(dst, mesh.tris, size);
    double mn, mx;
    cv::minMaxLoc(cov(cv::Rect(1, 1, size.width - 2, size.height - 2)), &mn, &mx);
    EXPECT_EQ(mn, 1) << "hole, seed " << seed;
    EXPECT_EQ(mx, 1) << "double coverage, seed " << seed;
  }
}

TEST(Warp, NoSeamsUnderDeformation) {
  // A smooth photo region warped by a random mesh deformation: no pixel far from both
  // neighbours (a seam or a hole would copy an unrelated source pixel or leave black).
  cv::Mat img = photo();
  auto mesh = feri::test::delaunay_mesh(img.size());
  auto dst = feri::test::face_motion(mesh, img.size(), 6.0f, 0.7f);
  Warper w(2);
  cv::Mat out;
  w.warp(img, mesh.pts, dst, mesh.tris, out);
  EXPECT_GT(w.last_stats().pixels_warped, 30000);
  cv::Mat black;
  cv::inRange(out, cv::Scalar(0, 0, 0), cv::Scalar(0, 0, 0), black);
  cv::Mat black_src;
  cv::inRange(img, cv::Scalar(0, 0, 0), cv::Scalar(0, 0, 0), black_src);
  EXPECT_LE(cv::countNonZero(black), cv::countNonZero(black_src) + 50);
}

TEST(Warp, ThreadCountDoesNotChangeTheResult) {
  cv::Mat img = photo();
  auto mesh = feri::test::delaunay_mesh(img.size());
  auto dst = feri::test::jitter(mesh, img.size(), 20.0f, 7);
  Warper w1(1), w3(3);
  cv::Mat a, b;
  w1.warp(img, mesh.pts, dst, mesh.tris, a);
  w3.warp(img, mesh.pts, dst, mesh.tris, b);
  EXPECT_EQ(cv::norm(a, b, cv::NORM_INF), 0);
}

TEST(Warp, VectorPathsGiveTheScalarPathsPixels) {
  // Every vertex moves (as with head motion): the SSE2 path and the CPU's best (AVX2 where
  // it has it), the spans of triangles reaching the border whose taps lie inside included,
  // against the scalar path.
  cv::Mat img = photo();
  auto mesh = feri::test::delaunay_mesh(img.size());
  cv::Mat fwd = cv::getRotationMatrix2D(cv::Point2f(250.3f, 310.7f), 4.0, 1.03);
  for (unsigned seed : {1u, 2u, 3u}) {
    auto dst = transform_points(fwd, feri::test::jitter(mesh, img.size(), 8.0f, seed));
    Warper reference(2, Warper::Path::kScalar);
    cv::Mat b;
    reference.warp(img, mesh.pts, dst, mesh.tris, b);
    for (Warper::Path path : kVectorPaths) {
      Warper fast(2, path);
      cv::Mat a;
      fast.warp(img, mesh.pts, dst, mesh.tris, a);
      EXPECT_GT(fast.last_stats().pixels_warped, int64_t(img.total() / 2));
      EXPECT_EQ(cv::norm(a, b, cv::NORM_INF), 0) << seed << " " << int(path);
    }
  }
}

TEST(Warp, VectorPathsGiveTheScalarPathsPixelsWhereSamplesLeaveTheImage) {
  // A grid whose source reaches past every side of the image, turned and shifted: spans of
  // every length whose first or last pixels sample outside (clamped) and the rest inside.
  cv::Mat img = photo();
  std::vector<cv::Point2f> src;
  std::vector<Tri> tris;
  const int cols = 15, rows = 17;
  for (int j = 0; j < rows; ++j)
    for (int i = 0; i < cols; ++i)
      src.emplace_back(-9.7f + float(i) * float(img.cols + 19) / (cols - 1), -8.3f + float(j) * float(img.rows + 17) / (rows - 1));
  for (int j = 0; j + 1 < rows; ++j)
    for (int i = 0; i + 1 < cols; ++i) {
      const int v = j * cols + i;
      tris.push_back({v, v + 1, v + cols});
      tris.push_back({v + 1, v + cols + 1, v + cols});
    }
  for (double angle : {-2.5, 1.5, 4.0}) {
    cv::Mat fwd = cv::getRotationMatrix2D(cv::Point2f(255.5f, 300.2f), angle, 0.99);
    fwd.at<double>(0, 2) += angle;
    const auto dst = transform_points(fwd, src);
    Warper reference(1, Warper::Path::kScalar);
    cv::Mat b;
    reference.warp(img, src, dst, tris, b);
    for (Warper::Path path : kVectorPaths) {
      Warper fast(1, path);
      cv::Mat a;
      fast.warp(img, src, dst, tris, a);
      EXPECT_GT(fast.last_stats().pixels_warped, int64_t(img.total() * 9 / 10));
      EXPECT_EQ(cv::norm(a, b, cv::NORM_INF), 0) << angle << " " << int(path);
    }
  }
}

TEST(Warp, BadInputThrows) {
  cv::Mat img(10, 10, CV_8UC3, cv::Scalar::all(0)), out;
  std::vector<cv::Point2f> p = {{0, 0}, {9, 0}, {0, 9}}, q = {{0, 0}, {9, 0}};
  std::vector<Tri> tris = {{0, 1, 2}}, bad = {{0, 1, 3}};
  Warper w(1);
  EXPECT_THROW(w.warp(img, p, q, tris, out), std::invalid_argument);
  EXPECT_THROW(w.warp(img, p, p, bad, out), std::invalid_argument);
  cv::Mat gray(10, 10, CV_8U);
  EXPECT_THROW(w.warp(gray, p, p, tris, out), std::invalid_argument);
  EXPECT_THROW(w.warp(img, p, p, tris, img), std::invalid_argument);
}
