# feri batch: the manifest, shards, records, results, the fit cache and the Slurm script
# (quick), and the command end to end: shards against one run, a killed run resumed, a bad
# manifest refused (slow: they render).
feri_test(test_batch SOURCES test_manifest.cpp test_batch_parts.cpp LIBS feri_model LABELS quick)
feri_test(test_batch_cli SOURCES test_batch_cli.cpp LIBS fap LABELS slow)
