// The lip edges from colour (feri/track/inner_lips.cpp): dlib's inner lip points moved to
// the lips' edges in the picture, the outer lips' edges at their middles, and the
// stabilised inner points moved towards their lips' bodies before encoding.
#pragma once

#include <array>
#include <opencv2/core.hpp>
#include <span>
#include <vector>

namespace feri {

struct InnerLipEdges {
  bool open = false;           // the colour leaves both lips' somewhere on this column
  float upper = 0, lower = 0;  // y of the upper and lower inner lip edges (when open)
  // Where an edge lies inside the guess (further into the mouth): the largest colour
  // distance between the two, in spreads (0 where the edge lies outside it).
  float upper_doubt = 0, lower_doubt = 0;
};
// A lip's colour in a YCrCb image (CV_32FC3) with 68 landmarks in its pixels: the median
// and the spread (1.4826 x the median absolute deviation, at least 4 levels) per channel of
// samples on the upper (or lower) lip near its outer contour.
struct LipColour {
  cv::Vec3f mean, sigma;
  float distance(const cv::Vec3f& ycc) const;  // RMS over the channels, in spreads
};
// Throws std::invalid_argument unless there are 68 landmarks.
LipColour lip_colour(const cv::Mat& ycc, std::span<const cv::Point2f> landmarks, bool lower);
// One column at x: from the outer upper lip point's height down to the outer lower one's,
// with the current guesses of the inner points between. An inner edge is where the colour
// is more than 3 spreads from both lips' (teeth, the cavity), to a quarter of a pixel.
InnerLipEdges inner_lip_edges(const cv::Mat& ycc, const LipColour& upper, const LipColour& lower, float x, float outer_up,
                              float inner_up, float inner_low, float outer_low);
// The inner lip middles and midpoints (61-63, 65-67) of 68 landmarks moved to the lips'
// edges in `bgr` (their heights only) where the mouth is open: out to an edge further out
// than the point, in to one further in only where the colour between is clearly lip
// (within 1.5 spreads); not at all where the edges are less than 0.05 inter-ocular
// distances apart (the line where closed lips meet), fully from 0.1 on.
void refine_inner_lips(const cv::Mat& bgr, std::vector<cv::Point2f>& landmarks);
// The outer lips' edges against the skin on three columns of 68 landmarks in `bgr`: the
// lower lip's lower edge under 56, 57 and 58, or (upper) the upper lip's upper edge over 50,
// 51 and 52. Column k is scanned from from[k] (a height on the lip) to to[k] (on the skin);
// the edge is where the colour passes halfway from the lip's (sampled as lip_colour does) to
// the skin's, in image pixels. NaN where it is not clear: the skin lies less than `clear`
// of the lip colour's spreads from it (a low-contrast lip in a small or soft picture), or no
// lip lies before it.
std::array<float, 3> outer_lip_edges(const cv::Mat& bgr, std::span<const cv::Point2f> landmarks, bool upper,
                                     const std::array<float, 3>& from, const std::array<float, 3>& to, float clear);
// The inner lip middles and midpoints of stabilised landmarks (encode_track) moved towards
// their lips' bodies: where each inner point would be had it moved from the neutral frame as
// its outer counterpart did (the FAP of the same name with "_o": lower_t_midlip and
// lower_t_midlip_o). The picture's point weighs 0.35 against the body's: the inner edges
// read a few pixels off the rendered vertices (the lower lip's inner part, the photo's line of
// contact stretched open, reads as not lip), and lips mostly move as bodies (real FAP
// streams move each inner point with its outer one). Where the lips meet, the
// picture shows only the line of contact: each inner point stays on its side of it or
// passes it towards its body (pressed lips pass each other in MPEG-4's terms,
// lower_t_midlip and raise_b_midlip both positive). Where they part (from 0.05 inter-ocular
// distances, fully from 0.1, as refine_inner_lips), an inner edge seen 0.05 or more from its
// body's place (fully from 0.075) is taken alone: the outer point's flow has lost the lip,
// as it does on the lower lip of xface's streams.
void move_towards_lip_bodies(std::vector<cv::Point2f>& stabilised, std::span<const cv::Point2f> neutral);

}  // namespace feri
