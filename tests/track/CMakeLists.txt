# Tracking a real face and encoding FAPs (issue 5): tests/track/test_track.cpp. Tests that
# need the setup cache (franck.mp4) or dlib's model skip with a message when they are absent.
feri_test(test_track SOURCES test_track.cpp LIBS feri_model)
feri_test(test_round_trip_real SOURCES test_round_trip_real.cpp LIBS feri_render fap LABELS slow TIMEOUT 1800)
