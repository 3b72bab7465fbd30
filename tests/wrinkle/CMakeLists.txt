# The wrinkle model: polar splines, masks, ratio images, PCA, SVR, model file, the render
# layer, and the synthetic performer with known truth (needs grace_hopper.jpg and dlib's
# model; skips with a message when they are absent).
feri_test(test_feri SOURCES test_feri.cpp LIBS feri_model LABELS quick)
# The commands end to end: train, eval, render --feri, and the default model on first use.
# Training the default model (franck.mp4 frames 0-949) takes minutes, and several times
# longer in the Debug+ASan build of CI: 1800 s each.
feri_test(test_train_cli SOURCES test_train_cli.cpp LIBS feri_model TIMEOUT 1800 LABELS slow)
# The wrinkle layer against a reference implementation kept in the test (same data needs).
feri_test(test_wrinkle_layer SOURCES test_wrinkle_layer.cpp LIBS feri_model LABELS quick)
