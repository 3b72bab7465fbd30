# The renderer's parts: warp, video, image files, the animation, and `feri render` end to end.
feri_test(test_warp SOURCES test_warp.cpp LIBS feri_render LABELS quick)
feri_test(test_video SOURCES test_video.cpp test_frame_pipe.cpp LIBS feri_render LABELS quick)
feri_test(test_animation SOURCES test_animation.cpp LIBS feri_render LABELS quick)
feri_test(test_image_io SOURCES test_image_io.cpp LIBS feri_render LABELS slow)
feri_test(test_render_cli SOURCES test_render_cli.cpp LIBS feri_render LABELS slow)
