# The feri command's outputs: atomic files (nothing left by an error or a kill) and pipes.
feri_test(test_outputs SOURCES test_outputs.cpp LIBS fap LABELS slow)
