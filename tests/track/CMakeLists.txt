# Tracking a real face and encoding FAPs (issue 5): tests/track/test_track.cpp. Tests that
# need the setup cache (franck.mp4) or dlib's model skip with a message when they are absent.
feri_test(test_track SOURCES test_track.cpp LIBS feri_model)
