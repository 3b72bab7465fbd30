// The mesh template and the face model file: validity, round trip, clear errors.
#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <set>

#include "fit_common.h"
#include "render/face_model.h"
#include "render/mesh_template.h"

namespace fs = std::filesystem;
using namespace feri::render;

TEST(MeshTemplate, IsValidAndShaped) {
  const MeshTemplate& t = mesh_template();
  EXPECT_TRUE(check_mesh_template(t).empty());
  EXPECT_GE(t.triangles.size(), 300u);
  EXPECT_LE(t.triangles.size(), 600u);
  for (const char* c : kCurveNames) EXPECT_TRUE(t.curves.count(c)) << c;
  // Upper and lower inner lips and eyelids are separate vertices with triangles between.
  int mouth = 0, eyes = 0, border = 0;
  for (const Triangle& tr : t.triangles) mouth += tr.region == Region::MouthInterior, eyes += tr.region == Region::EyeLeft || tr.region == Region::EyeRight;
  for (const TemplateVertex& v : t.vertices) border += v.role == VertexRole::Border;
  EXPECT_GE(mouth, 4);
  EXPECT_GE(eyes, 8);
  EXPECT_EQ(border, t.num_spokes);
  // The feature points FAPU need are vertices (the pupils come from the image).
  std::set<std::string> fps;
  for (const TemplateVertex& v : t.vertices) fps.insert(v.fp);
  for (const char* id : {"3.1", "3.3", "9.15", "2.2", "8.3", "8.4", "2.1", "4.1", "4.2"}) EXPECT_TRUE(fps.count(id)) << id;
}

TEST(MeshTemplate, MalformedFileIsAClearError) {
  const fs::path p = fs::temp_directory_path() / "feri-bad-template.json";
  std::ofstream(p) << "{\"format\": \"feri-face-mesh-template\", \"name\": 1}";
  try {
    load_mesh_template(p);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(p.string()), std::string::npos) << e.what();
  }
}

TEST(FaceFrame, ConvertsBothWays) {
  const fap::Vec3 v = image_to_face({10, 20}, 3);
  EXPECT_EQ(v.x, 10);
  EXPECT_EQ(v.y, -20);
  EXPECT_EQ(v.z, 3);
  EXPECT_EQ(face_to_image(v), cv::Point2f(10, 20));
}

class FaceModelFile : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    photo_ = fs::temp_directory_path() / "feri-fm-photo.jpg";
    fs::copy_file(feri::data::require(feri::data::Item::DefaultFace), photo_, fs::copy_options::overwrite_existing);
    model_ = new FaceModel(fit_photo(photo_, feri::test::detector()));
  }
  static void TearDownTestSuite() { delete model_; }
  static fs::path photo_;
  static FaceModel* model_;
};
fs::path FaceModelFile::photo_;
FaceModel* FaceModelFile::model_;

TEST_F(FaceModelFile, RoundTrips) {
  const fs::path json = fs::temp_directory_path() / "feri-fm.json";
  save_face_model(*model_, json);
  const FaceModel back = load_face_model(json);
  EXPECT_EQ(back.photo.path, model_->photo.path);
  EXPECT_EQ(back.photo.hash, model_->photo.hash);
  ASSERT_EQ(back.mesh.vertices.size(), model_->mesh.vertices.size());
  for (size_t i = 0; i < back.mesh.vertices.size(); ++i) {
    EXPECT_NEAR(back.mesh.vertices[i].p.x, model_->mesh.vertices[i].p.x, 1e-3);
    EXPECT_EQ(back.mesh.vertices[i].role, model_->mesh.vertices[i].role);
    EXPECT_EQ(back.mesh.vertices[i].fp, model_->mesh.vertices[i].fp);
  }
  EXPECT_EQ(back.mesh.triangles.size(), model_->mesh.triangles.size());
  EXPECT_EQ(back.feature_points.size(), model_->feature_points.size());
  EXPECT_NEAR(back.fapu.es, model_->fapu.es, 1e-9);
  EXPECT_EQ(back.mesh.curves, model_->mesh.curves);
}

void expect_error(const std::string& text, const fs::path& json, const std::string& needle, bool check_photo = true) {
  try {
    face_model_from_json(text, json, check_photo);
    FAIL() << "accepted; expected an error about " << needle;
  } catch (const FaceModelError& e) {
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(json.string()), std::string::npos) << e.what();
  }
}

TEST_F(FaceModelFile, MismatchesAreClearErrors) {
  const fs::path json = fs::temp_directory_path() / "feri-fm2.json";
  const nlohmann::json good = nlohmann::json::parse(face_model_to_json(*model_, json));
  auto with = [&](auto edit) {
    nlohmann::json j = good;
    edit(j);
    return j.dump();
  };
  expect_error("{ not json", json, "not a valid face model");
  expect_error(with([](auto& j) { j["version"] = 99; }), json, "version 99");
  expect_error(with([](auto& j) { j["mesh"]["triangles"][3][1] = 100000; }), json, "vertex index 100000");
  expect_error(with([](auto& j) { j["mesh"]["curves"]["mouth"][0] = -4; }), json, "curve mouth");
  expect_error(with([](auto& j) { j["landmarks"].erase(0); }), json, "68 landmarks");
  // Floats beyond the range of the type they are read as (undefined behaviour in the cast).
  expect_error(with([](auto& j) { j["mesh"]["triangles"][3][1] = 1.6e17; }), json, "number out of range (1.6e+17)");
  expect_error(with([](auto& j) { j["fapu"]["ES"] = -1e300; }), json, "number out of range");
  expect_error(with([](auto& j) { j["photo"]["path"] = "no-such-photo.jpg"; }), json, "is missing");
  expect_error(with([](auto& j) { j["photo"]["hash"] = "fnv1a64:0000000000000000"; }), json, "has changed");
  // Without the photo check, a moved photo is fine.
  EXPECT_NO_THROW(face_model_from_json(with([](auto& j) { j["photo"]["path"] = "gone.jpg"; }), json, false));
}
