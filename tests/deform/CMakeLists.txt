feri_test(test_deform SOURCES test_deform.cpp LIBS feri_render)
feri_test(test_render_cli SOURCES test_render_cli.cpp LIBS feri_render)
