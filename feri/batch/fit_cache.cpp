#include "feri/batch/fit_cache.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>

#include "render/mesh_template.h"

namespace feri::batch {
namespace fs = std::filesystem;

void with_file_lock(const fs::path& lock_path, const std::function<void()>& fn) {
  const int fd = ::open(lock_path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0666);
  if (fd < 0) throw std::runtime_error(lock_path.string() + ": cannot open the lock file: " + std::strerror(errno));
  int rc;
  while ((rc = ::flock(fd, LOCK_EX)) != 0 && errno == EINTR) {
  }
  if (rc != 0) {
    const int e = errno;
    ::close(fd);
    throw std::runtime_error(lock_path.string() + ": cannot lock: " + std::strerror(e));
  }
  try {
    fn();
  } catch (...) {
    ::close(fd);  // closing releases the lock
    throw;
  }
  ::close(fd);
}

render::FaceModel cached_fit(const fs::path& dir, const fs::path& photo, const std::string& frame,
                             const std::function<render::FaceModel()>& fit) {
  std::string name = render::hash_file(photo);
  name = name.substr(name.find(':') + 1);
  if (!frame.empty()) name += "-frame-" + frame;
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (!fs::is_directory(dir, ec)) throw std::runtime_error(dir.string() + ": cannot create the face cache folder");
  const fs::path json_path = dir / (name + ".json");
  render::FaceModel model;
  with_file_lock(dir / (name + ".lock"), [&] {
    if (fs::is_regular_file(json_path, ec)) {
      try {
        model = render::load_face_model(json_path, false);
        if (model.mesh.template_version == render::mesh_template().version) return;
      } catch (const std::exception&) {
        // Unreadable (not ours, or from another version): fitted again below.
      }
    }
    render::save_face_model(fit(), json_path);
    model = render::load_face_model(json_path, false);
  });
  model.photo.path = fs::absolute(photo, ec);
  return model;
}

}  // namespace feri::batch
