// The face-mesh template (spec/face-mesh-template.json, documented in
// spec/face-mesh-template.md): one fixed topology shared by every fitted face.
//
// Template coordinates: the mean frontal face with the eye centres at (-0.5, 0) and
// (0.5, 0) (unit inter-ocular distance, image orientation: x right, y down). Border
// vertices have no template position: fit places them on the image border.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "render/face_model.h"

namespace feri::render {

struct TemplateVertex {
  cv::Point2d p;               // template coordinates (unused for Border)
  VertexRole role = VertexRole::Passive;
  std::string fp;              // feature point id for Feature vertices
  int landmark = -1;           // iBUG index the vertex sits on, -1 when none
  std::vector<int> landmark_mean;  // or: the mean of these landmarks (eyelid middles)
  double depth = 0;            // in inter-ocular distances
  int mirror = -1;             // the left/right mirror vertex (itself on the midline)
  int spoke = -1;              // outline/ring/border vertices: index of their spoke
  int ring = -1;               // 0 outline, 1 and 2 the rings, 3 the border
};

struct MeshTemplate {
  std::string name;  // "feri-face-mesh"
  int version = 0;
  std::vector<TemplateVertex> vertices;
  std::vector<Triangle> triangles;
  Curves curves;
  int num_spokes = 0;
  std::vector<double> ring_t;      // where rings 1 and 2 sit between outline and border (0..1)
  // Spokes whose border vertex is an image corner, in spoke order: bottom-left,
  // bottom-right, top-right, top-left (spokes run down the jaw, then over the forehead).
  std::array<int, 4> corner_spokes{};
  std::vector<std::array<int, 4>> spoke_vertices;  // [spoke][ring] -> vertex index
};

// The template from spec/ (loaded once, cached). Throws std::runtime_error naming the file.
const MeshTemplate& mesh_template();
MeshTemplate load_mesh_template(const std::filesystem::path& json_path);
std::filesystem::path mesh_template_path();  // FERI_SOURCE_DIR/spec/face-mesh-template.json or $FERI_SPEC_DIR
// Validates topology: indices, orientation, every edge of a curve is a mesh edge. Returns
// the problems found (empty when valid).
std::vector<std::string> check_mesh_template(const MeshTemplate& t);

// Places the two rings and the border from the outline (ring 0) positions already in
// `pos` (one entry per template vertex): border vertices evenly along the image sides
// between the corner spokes (the rectangle [0, w-1] x [0, h-1]), rings between.
void place_outer_vertices(const MeshTemplate& t, std::vector<cv::Point2f>& pos, cv::Size image);

}  // namespace feri::render
