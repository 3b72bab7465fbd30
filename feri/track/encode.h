// A track encoded as FAPs. Each frame is stabilised to the neutral frame's pose (roll,
// scale, position, and the head's turn and nod undone through the mesh template's depths:
// NeutralPose, the renderer's own model), its inner lip points move towards their lips'
// bodies (move_towards_lip_bodies), its landmarks become MPEG-4 feature points
// (landmark_map.h) and fap::encode_displacements turns them into FAPs, after the
// displacement that the jaw and eyelid FAPs carry onto other points (spec/fap-influence.tsv)
// is taken off those points, so that rendering the FAPs moves each point once. FAPs 48-50
// are the head pose relative to the neutral frame (NeutralPose). FAPs the landmarks cannot
// observe are masked out; frames where the face was lost are masked out entirely.
#pragma once

#include <bitset>
#include <cstdint>
#include <vector>

#include "fap/fap.h"
#include "feri/track/track.h"

namespace feri {

// The FAPs the tracker observes: every displacement FAP whose feature point is in the
// landmark map and moves in the image plane (x or y), and FAPs 48-50.
std::bitset<fap::kNumFaps> observable_faps();

struct Encoded {
  int64_t neutral = 0;
  fap::Fapu fapu;
  std::vector<fap::Frame> frames;  // one per tracked frame; lost frames have an empty mask
};
// neutral < 0: choose_neutral_frame. Throws TrackError when the neutral frame has no face
// or is out of range.
Encoded encode_track(const Track& track, int64_t neutral = -1, bool round = true);

}  // namespace feri
