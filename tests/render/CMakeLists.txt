feri_test(test_warp SOURCES test_warp.cpp LIBS feri_render)
feri_test(test_video SOURCES test_video.cpp LIBS feri_render)
feri_test(test_animation SOURCES test_animation.cpp LIBS feri_render)
