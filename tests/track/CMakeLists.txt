# Tracking a real face and encoding FAPs: one test file per kind. Tests that need the setup
# cache (franck.mp4) or dlib's model skip with a message when they are absent.
feri_test(test_track_units SOURCES test_track_units.cpp LIBS feri_model LABELS quick)
feri_test(test_track_cli SOURCES test_track_cli.cpp LIBS feri_model LABELS quick)
feri_test(test_track_video SOURCES test_track_video.cpp LIBS feri_model LABELS slow)
feri_test(test_closed_loop SOURCES test_closed_loop.cpp LIBS feri_model LABELS slow)
feri_test(test_closed_loop_speech SOURCES test_closed_loop_speech.cpp LIBS feri_model LABELS slow)
feri_test(test_round_trip_real SOURCES test_round_trip_real.cpp LIBS feri_model LABELS slow TIMEOUT 1800)
feri_test(test_tracker_on_renderer SOURCES test_tracker_on_renderer.cpp LIBS feri_model LABELS slow)
feri_test(test_render_sensitivity SOURCES test_render_sensitivity.cpp LIBS feri_model LABELS slow)
