// An animation: one FAP stream driving any number of faces in sync ("transfer"), side by
// side in one picture per frame, written to a video.
//
// Each face (an actor) has its photo, deformer and compositor; the animation lays the
// actors out left to right at the first face's height (each scaled to it, its aspect
// kept), scales the row to the output size when one is asked for, and runs the frame
// loop: read, resolve by the policy, expand FAP 1/2, deform, composite, write.
// Per-face steps of the compositor that live above render/ (the wrinkle model in feri/)
// come in as source layers (render/composite.h), one per face.
#pragma once

#include <functional>
#include <memory>
#include <opencv2/core.hpp>
#include <span>
#include <string>
#include <vector>

#include "fap/fap.h"
#include "render/composite.h"
#include "render/face_model.h"
#include "render/video.h"

namespace feri::render {

struct AnimationOptions {
  fap::Policy policy = fap::Policy::Hold;  // FAPs a frame does not transmit
  bool crop_faces = false;  // each actor shows face_crop() of its photo instead of the whole photo
  cv::Size size;            // the output frame size; empty: the actors' row as it is
  int threads = 0;          // warp threads per actor (0: all cores)
  // Told once when the stream moves a FAP the mesh cannot show (Deformer::ignored).
  // Default: "feri: warning: ..." on stderr.
  std::function<void(const std::string&)> warn;
};

class Animation {
 public:
  // Reads each face's photo and checks it against its model (std::runtime_error naming the
  // photo otherwise). At least one face.
  explicit Animation(std::vector<FaceModel> faces, const AnimationOptions& options = {});
  ~Animation();
  Animation(const Animation&) = delete;
  Animation& operator=(const Animation&) = delete;

  // Adds make(face)'s layer to every actor's compositor (one layer per face, same order).
  void add_source_layers(const std::function<SourceLayer(const FaceModel&)>& make);

  cv::Size size() const;  // the output frame size

  // The output picture of one resolved frame with FAP 1/2 expanded; valid until the next call.
  const cv::Mat& render(const fap::Frame& expanded);

  // The frame loop: every frame of `reader` rendered and written; after each,
  // on_frame(index, picture). Returns the number of frames. Does not finish the writer.
  using FrameCallback = std::function<void(int64_t index, const cv::Mat& picture)>;
  int64_t run(fap::Source& reader, VideoWriter& writer, const FrameCallback& on_frame = {});

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// A face-centred crop: the detector's box grown to show the head, inside the photo, even-sized.
cv::Rect face_crop(const FaceModel& face, cv::Size image);

// A grid of `frames` (every `every`th frame of a video, numbered so), at most 8 a row, each
// a third of the frame's width.
cv::Mat contact_sheet(std::span<const cv::Mat> frames, int every);

}  // namespace feri::render
