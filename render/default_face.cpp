#include "render/default_face.h"

#include <cstdio>
#include <optional>

#include "render/data_paths.h"
#include "render/fit.h"
#include "render/mesh_template.h"

namespace feri::render {

FaceModel default_face(const std::function<const LandmarkDetector&()>& detector,
                       const std::function<void(const std::string&)>& note) {
  auto say = [&](const std::string& s) {
    if (note)
      note(s);
    else
      std::fprintf(stderr, "feri: %s\n", s.c_str());
  };
  const std::filesystem::path photo = data::require(data::Item::DefaultFace);
  const std::filesystem::path cached = data::cache_dir() / "default-face.json";
  std::error_code ec;
  if (std::filesystem::is_regular_file(cached, ec)) {
    try {
      FaceModel m = load_face_model(cached, true);
      if (m.mesh.template_version == mesh_template().version && std::filesystem::equivalent(m.photo.path, photo, ec))
        return m;
    } catch (const std::exception& e) {
      say(std::string("the cached default face is unusable (") + e.what() + "); fitting it again");
    }
  }
  say("fitting the default face " + photo.string() + " (once; cached in " + cached.string() + ")");
  const FaceModel fitted = fit_photo(photo, detector());
  save_face_model(fitted, cached);
  // As the cache will read it back (the file rounds positions to 1/1000 px), so that the
  // first render is the same as every later one.
  return face_model_from_json(face_model_to_json(fitted, cached), cached, false);
}

FaceModel default_face() {
  std::optional<LandmarkDetector> d;
  return default_face([&]() -> const LandmarkDetector& {
    if (!d) d.emplace();
    return *d;
  });
}

}  // namespace feri::render
