feri_test(test_deform SOURCES test_deform.cpp LIBS feri_render LABELS quick)
