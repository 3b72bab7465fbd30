// The face model: one photo with its fitted mesh, ready for the renderer to animate.
// Saved as versioned JSON (spec/face-model.md). Every face shares the topology of the mesh
// template (spec/face-mesh-template.json), so two faces correspond vertex for vertex.
//
// Coordinates: image pixels (x right, y down, pixel centres at integers) unless a function
// says otherwise. The MPEG-4 face frame (fap::FeaturePoints) has y up and x to the face's
// left; image_to_face()/face_to_image() convert between the two.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <map>
#include <opencv2/core.hpp>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "fap/fap.h"
#include "render/curves.h"

namespace feri::render {

constexpr int kFaceModelVersion = 1;
constexpr int kNumLandmarks = 68;  // iBUG 68 (dlib's shape predictor)

// What a mesh vertex is for.
enum class VertexRole : uint8_t {
  Feature,  // an MPEG-4 feature point (MeshVertex::fp names it); moved by the FAPs
  Passive,  // follows the feature points (thin-plate spline)
  Border,   // on the image border: never moves, so the background never tears
};
const char* role_name(VertexRole r);  // "feature", "passive", "border"
VertexRole parse_role(std::string_view name);  // throws std::invalid_argument

struct MeshVertex {
  cv::Point2f p;              // image pixels
  VertexRole role = VertexRole::Passive;
  std::string fp;             // feature point id ("8.3") when role == Feature, else ""
  int landmark = -1;          // iBUG index this vertex was fitted to, -1 when none
  float depth = 0;            // pixels towards the viewer, relative to the outline (pseudo-3D rotation)
};

// What a triangle covers; the compositor treats the holes in the face specially.
enum class Region : uint8_t { Skin, MouthInterior, EyeLeft, EyeRight, Background };
const char* region_name(Region r);  // "skin", "mouth", "eye_left", "eye_right", "background"
Region parse_region(std::string_view name);  // throws std::invalid_argument

struct Triangle {
  std::array<int, 3> v{};  // vertex indices, clockwise on screen (Mesh::signed_area2 > 0)
  Region region = Region::Skin;
};

// The seven closed edge curves (render/curves.h) by name, as vertex index lists (closed: the
// last vertex connects back to the first).
using Curves = std::map<std::string, std::vector<int>, std::less<>>;

struct Mesh {
  std::vector<MeshVertex> vertices;
  std::vector<Triangle> triangles;
  Curves curves;
  std::string template_name;  // "feri-face-mesh"
  int template_version = 0;

  int find_feature(std::string_view id) const;  // vertex index or -1
  // Twice the signed area of triangle t in image coordinates (> 0: clockwise on screen,
  // the template's orientation). A flipped triangle has the opposite sign.
  double signed_area2(const Triangle& t) const;
};

struct Photo {
  std::filesystem::path path;  // absolute in memory; saved relative to the JSON file
  int width = 0, height = 0;   // after EXIF orientation
  std::string hash;            // "fnv1a64:<16 hex digits>" of the file's bytes
  int64_t frame = -1;          // the frame of a video the face was fitted on; -1: a still image
};

// What the fit measured (printed by `feri fit`, kept in the file for later inspection).
struct FitDiagnostics {
  double rms_landmark_px = 0;   // RMS distance, fitted landmark vertices to dlib's landmarks
  double rms_landmark_iod = 0;  // the same divided by the inter-ocular distance
  double iod_px = 0;            // distance between the eye centres (landmark means)
  int ceres_iterations = 0;
  double initial_cost = 0, final_cost = 0;
  double seconds = 0;           // detection + landmarks + placement + refinement
  double yaw_deg = 0, roll_deg = 0;  // rough head pose estimated from the landmarks
  std::vector<std::string> warnings;  // non-frontal / non-neutral photo, face near the border
};

struct FaceModel {
  Photo photo;
  cv::Rect face_box;                        // the detector's box
  std::vector<cv::Point2f> landmarks;       // 68, dlib's (LandmarkDetector::stable_landmarks), image pixels
  std::map<std::string, cv::Point2f, std::less<>> feature_points;  // id -> image pixels (refined)
  fap::Fapu fapu;                           // from the refined feature points
  Mesh mesh;
  FitDiagnostics fit;

  // The feature points in the MPEG-4 face frame (what fap::compute_fapu and the encoder take).
  fap::FeaturePoints face_frame_points() const;
};

// Image pixels <-> MPEG-4 face frame: y negated (up); x kept, because a face looking at the
// camera has its left on the image's right, so "x to the face's left" is image +x (that is
// what makes ES0 = 3.5.x - 3.6.x and MW0 = 8.3.x - 8.4.x positive). Depth maps to z
// (towards the viewer). The origin is the image origin: only differences are meaningful.
fap::Vec3 image_to_face(cv::Point2f p, double depth = 0);
cv::Point2f face_to_image(const fap::Vec3& v);

// A face model file that cannot be used: names the file and what is wrong.
struct FaceModelError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// Writes the JSON text (photo path relative to `json_path`'s folder when possible).
std::string face_model_to_json(const FaceModel& m, const std::filesystem::path& json_path);
// Parses and validates (version, 68 landmarks, indices in range, roles, curve names,
// positive FAPU). check_photo: the photo must exist and its hash must match.
FaceModel face_model_from_json(const std::string& text, const std::filesystem::path& json_path,
                               bool check_photo = true);

// File versions. save() writes the text through a temporary file renamed on success.
void save_face_model(const FaceModel& m, const std::filesystem::path& json_path);
FaceModel load_face_model(const std::filesystem::path& json_path, bool check_photo = true);

// "fnv1a64:0123456789abcdef" of a file's bytes; throws FaceModelError when unreadable.
std::string hash_file(const std::filesystem::path& path);

}  // namespace feri::render
