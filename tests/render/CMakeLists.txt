feri_test(test_warp SOURCES test_warp.cpp LIBS feri_render)
feri_test(test_video SOURCES test_video.cpp test_frame_pipe.cpp LIBS feri_render)
