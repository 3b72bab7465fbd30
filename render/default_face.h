// The built-in default face: grace_hopper.jpg (python-matplotlib-data), fitted on first use
// and cached as default-face.json in the cache folder (render/data_paths.h). A cached model whose
// photo hash or template version no longer matches is fitted again.
#pragma once

#include <functional>
#include <string>

#include "render/face_model.h"
#include "render/landmarks.h"

namespace feri::render {

// `detector` is created only when a fit is needed. `note` receives "fitting the default
// face ..." messages (default: stderr).
FaceModel default_face(const std::function<const LandmarkDetector&()>& detector,
                       const std::function<void(const std::string&)>& note = {});
// The same with a detector of its own, built only when the fit has to run.
FaceModel default_face();

}  // namespace feri::render
