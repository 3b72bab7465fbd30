// Reads a FAP file from memory with feri::fap and lists the video kinds of feri::render.
#include <cstdio>

#include "fap/fap.h"
#include "render/video.h"

int main() {
  const fap::Stream s = fap::read_stream_from_memory(
      "2.1 consumer 25 1\n0 0 1 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 "
      "0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0\n0 120\n",
      "memory");
  std::printf("fap %s frames/s, %zu frame, FAP 3 = %g; video kinds %zu\n", fap::format_rate(s.header.rate).c_str(),
              s.frames.size(), s.frames[0].value(3), feri::render::video_kinds().size());
}
