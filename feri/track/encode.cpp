#include "feri/track/encode.h"

#include <optional>
#include <utility>

#include "feri/track/head_pose.h"
#include "feri/track/inner_lips.h"
#include "feri/track/landmark_map.h"
#include "feri/track/neutral_frame.h"

namespace feri {

std::bitset<fap::kNumFaps> observable_faps() {
  std::bitset<fap::kNumFaps> m;
  for (const fap::FapInfo& f : fap::fap_table()) {
    if (f.axis != fap::Axis::X && f.axis != fap::Axis::Y) continue;
    for (const LandmarkFeaturePoint& p : landmark_feature_points())
      if (p.id == f.feature_point) m.set(size_t(f.number - 1));
  }
  const fap::FapGroup& head = fap::fap_group(fap::kHeadGroup);  // from the head pose
  for (int n = head.first; n <= head.last; ++n) m.set(size_t(n - 1));
  return m;
}

Encoded encode_track(const Track& track, int64_t neutral, bool round) {
  Encoded out;
  if (neutral < 0) neutral = choose_neutral_frame(track);
  if (neutral >= int64_t(track.frames.size()))
    throw TrackError(track.source + ": neutral frame " + std::to_string(neutral) + " is out of range (the video has " +
                     std::to_string(track.frames.size()) + " frames)");
  const TrackedFrame& n = track.frames[size_t(neutral)];
  if (!n.found) throw TrackError(track.source + ": neutral frame " + std::to_string(neutral) + " has no face");
  out.neutral = neutral;
  const fap::FeaturePoints nfp = feature_points_from_landmarks(n.landmarks);
  try {
    out.fapu = fap::compute_fapu(nfp);
  } catch (const std::invalid_argument& e) {
    throw TrackError(track.source + ": neutral frame " + std::to_string(neutral) + ": " + e.what());
  }
  std::optional<NeutralPose> pose;
  try {
    pose.emplace(n.landmarks, track.windows);
  } catch (const std::exception& e) {
    throw TrackError(track.source + ": " + e.what());
  }
  const std::bitset<fap::kNumFaps> obs = observable_faps();
  const fap::EncodeOptions eo{round};
  // FAPs that carry other feature points with them (the jaw the lower lip, the lids their
  // side points): the renderer adds weight x their displacement to those points, so it is
  // taken off before the points' own FAPs are measured. fap_influences lists a FAP's own
  // point too (weight 1): that one is its measurement, not carried.
  auto carried = [](int k) {
    std::vector<fap::Influence> v;
    for (const fap::Influence& in : fap::fap_influences(k))
      if (in.feature_point != fap::fap_info(k).feature_point) v.push_back(in);
    return v;
  };
  std::vector<std::pair<int, std::vector<fap::Influence>>> carriers;
  for (int k = 1; k <= fap::kNumFaps; ++k)
    if (auto v = carried(k); !v.empty()) carriers.emplace_back(k, std::move(v));
  out.frames.reserve(track.frames.size());
  for (size_t i = 0; i < track.frames.size(); ++i) {
    const TrackedFrame& f = track.frames[i];
    fap::Frame fr;
    if (f.found) {
      const RelativePose rp = pose->fit(f.landmarks);
      // Displacements are measured with the whole pose undone through the template depths
      // (NeutralPose::stabilise, the renderer's own model): a turn or a nod shifts each point
      // by its depth, which a similarity cannot undo, so yaw and pitch would leak into the
      // lips, lids and brows.
      std::vector<cv::Point2f> stabilised = pose->stabilise(f.landmarks, rp);
      move_towards_lip_bodies(stabilised, n.landmarks);
      fap::FeaturePoints cur = feature_points_from_landmarks(stabilised);
      const fap::Frame first = fap::encode_displacements(nfp, cur, out.fapu, eo);
      for (const auto& [k, influences] : carriers) {
        if (!first.has(k) || !obs.test(size_t(k - 1)) || first.value(k) == 0) continue;
        const fap::Vec3 d = fap::displacement(k, first.value(k), out.fapu);
        for (const fap::Influence& in : influences) {
          auto it = cur.find(in.feature_point);
          if (it == cur.end()) continue;
          it->second.x -= d.x * in.weight, it->second.y -= d.y * in.weight, it->second.z -= d.z * in.weight;
        }
      }
      fr = fap::encode_displacements(nfp, cur, out.fapu, eo);
      for (const auto& c : carriers)
        if (first.has(c.first)) fr.set(c.first, first.value(c.first));
      fr.mask &= obs;
      fr.set(48, fap::encode_rotation(48, rp.pitch, eo));
      fr.set(49, fap::encode_rotation(49, rp.yaw, eo));
      fr.set(50, fap::encode_rotation(50, rp.roll, eo));
    }
    fr.number = int64_t(i);
    out.frames.push_back(fr);
  }
  return out;
}

}  // namespace feri
