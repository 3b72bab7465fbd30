// Where the tracker's flow reads the eyelids (feri/track/tracker.cpp). The lid landmarks sit
// on the lid's edge, where a Lucas-Kanade window centred on them is half lid and half eye
// opening, and the eyeball stays while the lid moves: the flow then reads about half the
// lid's motion. Their windows sit on the lid instead, shifted half a window away from the
// opening. An upper lid's window then holds the skin above the lid, which a brow raise
// lifts: the skin between the lid and the brow stretches, so the window also moves by its
// share of the way up to the brow times the brow's motion, which is taken off.
#pragma once

#include <opencv2/core.hpp>
#include <span>
#include <vector>

namespace feri {

// One of the upper lid landmarks (iBUG 37, 38, 43, 44).
bool is_upper_lid(size_t landmark);

// Per landmark of 68, the shift from the point to the centre of its `window`-pixel flow
// window: half a window across the line through the outer eye corners, away from the eye
// opening, for the lid landmarks (37, 38, 40, 41, 43, 44, 46, 47); zero for the others (and
// for all where there are not 68).
std::vector<cv::Point2f> lid_window_shifts(std::span<const cv::Point2f> landmarks, int window);

// Lucas-Kanade's answer is about its window's motion weighted by the square of the
// picture's slope: per landmark, that weighted mean of the height (pixels, up the face)
// above an upper lid point across its shifted window in `grey` (CV_8U); zero for the
// others, half a window where the window is flat.
std::vector<float> lid_window_heights(const cv::Mat& grey, std::span<const cv::Point2f> landmarks, int window);

// Per landmark, what an upper lid's window moved by with the brow above it from landmarks
// `a` to `b`: the brow's motion relative to the eye's corners (which move with the head
// alone), interpolated along the eye line at the lid point, times the window's height
// (`heights`, from lid_window_heights) over the lid point's distance below the brow. Zero for
// the other landmarks, and where a point it rests on did not track (`ok`, per landmark;
// empty: all did) or the brow is within a window of the lid.
std::vector<cv::Point2f> brow_lifts(std::span<const cv::Point2f> a, std::span<const cv::Point2f> b,
                                    std::span<const uchar> ok, std::span<const float> heights, int window);

}  // namespace feri
