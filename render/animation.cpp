#include "render/animation.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

#include "render/deform.h"
#include "render/image_io.h"
#include "render/photo.h"

namespace feri::render {

// One face being animated: its model, photo, deformer and compositor.
struct Actor {
  FaceModel model;
  cv::Mat photo;
  std::unique_ptr<Deformer> deformer;
  std::unique_ptr<Compositor> compositor;
  cv::Rect crop;  // the part of its frame that goes to the output
  int width = 0;  // its width in the row, at the row's height
  std::vector<cv::Point2f> deformed;
  cv::Mat frame;
};

struct Animation::Impl {
  AnimationOptions options;
  // Compositors keep references to their actor's model and photo: the actors never move.
  std::vector<std::unique_ptr<Actor>> actors;
  int height = 0, width = 0;      // the row of actors
  cv::Size size;                  // the output
  cv::Mat canvas, out;
};

namespace {

std::unique_ptr<Actor> make_actor(FaceModel model, const AnimationOptions& o) {
  auto ac = std::make_unique<Actor>();
  ac->model = std::move(model);
  ac->photo = read_photo(ac->model.photo);
  if (ac->photo.cols != ac->model.photo.width || ac->photo.rows != ac->model.photo.height)
    throw std::runtime_error(ac->model.photo.path.string() + ": the photo is " + std::to_string(ac->photo.cols) + "x" +
                             std::to_string(ac->photo.rows) + " but its face model says " +
                             std::to_string(ac->model.photo.width) + "x" + std::to_string(ac->model.photo.height));
  ac->deformer = std::make_unique<Deformer>(ac->model);
  ac->compositor = std::make_unique<Compositor>(ac->model, ac->photo, o.threads);
  ac->crop = o.crop_faces ? face_crop(ac->model, ac->photo.size()) : cv::Rect(0, 0, ac->photo.cols, ac->photo.rows);
  return ac;
}

void default_warn(const std::string& s) { std::fprintf(stderr, "feri: warning: %s\n", s.c_str()); }

// The first FAP of f that moves and that the mesh cannot show; 0 when none.
int first_ignored(const fap::Frame& f) {
  for (int k = 3; k <= fap::kNumFaps; ++k)
    if (f.has(k) && f.value(k) != 0 && Deformer::ignored(k)) return k;
  return 0;
}

}  // namespace

Animation::Animation(std::vector<FaceModel> faces, const AnimationOptions& options) : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  if (faces.empty()) throw std::invalid_argument("an animation needs at least one face");
  m.options = options;
  if (!m.options.warn) m.options.warn = default_warn;
  for (FaceModel& f : faces) m.actors.push_back(make_actor(std::move(f), m.options));
  // Side by side at the first face's height.
  m.height = m.actors[0]->crop.height;
  for (auto& ac : m.actors) {
    ac->width = int(std::lround(double(ac->crop.width) * m.height / ac->crop.height));
    m.width += ac->width;
  }
  m.size = options.size.empty() ? cv::Size(m.width, m.height) : options.size;
  m.canvas.create(m.height, m.width, CV_8UC3);
}

Animation::~Animation() = default;

void Animation::add_source_layers(const std::function<SourceLayer(const FaceModel&)>& make) {
  for (auto& ac : impl_->actors) ac->compositor->add_source_layer(make(ac->model));
}

cv::Size Animation::size() const { return impl_->size; }

const cv::Mat& Animation::render(const fap::Frame& g) {
  Impl& m = *impl_;
  int x = 0;
  for (auto& ac : m.actors) {
    ac->deformer->deform(g, ac->deformed);
    ac->compositor->render(ac->deformed, g, ac->frame);
    cv::Mat part = ac->frame(ac->crop);
    cv::Mat dst = m.canvas(cv::Rect(x, 0, ac->width, m.height));
    if (part.size() == dst.size())
      part.copyTo(dst);
    else
      cv::resize(part, dst, dst.size(), 0, 0, cv::INTER_AREA);
    x += ac->width;
  }
  if (m.canvas.size() == m.size)
    m.out = m.canvas;
  else
    cv::resize(m.canvas, m.out, m.size, 0, 0, cv::INTER_AREA);
  return m.out;
}

int64_t Animation::run(fap::Source& reader, VideoWriter& writer, const FrameCallback& on_frame) {
  fap::Resolver resolver(impl_->options.policy);
  bool warned_ignored = false;
  fap::Frame f;
  int64_t n = 0;
  while (reader.next(f)) {
    if (!warned_ignored)
      if (const int k = first_ignored(f)) {
        impl_->options.warn(reader.file() + ": FAP " + std::to_string(k) + " (" + fap::fap_info(k).name +
                            ") and the other tongue, ear, thrust and pupil FAPs are not shown");
        warned_ignored = true;
      }
    const cv::Mat& picture = render(fap::expand_high_level(resolver.resolve(f)));
    writer.write(picture);
    if (on_frame) on_frame(n, picture);
    ++n;
  }
  return n;
}

cv::Rect face_crop(const FaceModel& m, cv::Size image) {
  cv::Rect b = m.face_box;
  if (b.area() <= 0) return {0, 0, image.width, image.height};
  int side = int(std::max(b.width, b.height) * 2.2);
  cv::Point c(b.x + b.width / 2, b.y + b.height / 2 - b.height / 10);
  cv::Rect r(c.x - side / 2, c.y - side / 2, side, side);
  r &= cv::Rect(0, 0, image.width, image.height);
  r.width &= ~1;
  r.height &= ~1;
  return r;
}

cv::Mat contact_sheet(std::span<const cv::Mat> sheet, int every) {
  if (sheet.empty()) return {};
  const cv::Size frame = sheet[0].size();
  const int cols = std::min<int>(8, int(sheet.size()));
  const int rows = int((sheet.size() + size_t(cols) - 1) / size_t(cols));
  const int tw = std::max(16, frame.width / 3), th = std::max(16, frame.height * tw / frame.width);
  cv::Mat grid(rows * th, cols * tw, CV_8UC3, cv::Scalar(255, 255, 255));
  for (size_t i = 0; i < sheet.size(); ++i) {
    cv::Mat cell = grid(cv::Rect(int(i % size_t(cols)) * tw, int(i / size_t(cols)) * th, tw, th));
    cv::resize(sheet[i], cell, cell.size(), 0, 0, cv::INTER_AREA);
    cv::putText(cell, std::to_string(i * size_t(every)), {4, 16}, cv::FONT_HERSHEY_SIMPLEX, 0.45,
                cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
  }
  return grid;
}

}  // namespace feri::render
