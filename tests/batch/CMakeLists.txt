# feri batch: the manifest, shards, records, results, the fit cache and the Slurm script
# (quick), and the command end to end: shards against one run, a killed run resumed, a bad
# manifest refused (slow: they render).
feri_test(test_batch SOURCES test_manifest.cpp test_batch_parts.cpp LIBS feri_model LABELS quick)
feri_test(test_batch_cli SOURCES test_batch_cli.cpp LIBS fap LABELS slow)
# The same through a Slurm job array on a one-node cluster started by slurm_cluster.sh
# (skips where Slurm is not installed).
feri_test(test_batch_slurm SOURCES test_batch_slurm.cpp LABELS slow)
target_compile_definitions(test_batch_slurm PRIVATE FERI_SLURM_CLUSTER="${CMAKE_CURRENT_SOURCE_DIR}/slurm_cluster.sh")
# examples/k8s-indexed-job.yaml: its fields, and its pods' command run here for every index.
feri_test(test_k8s_example SOURCES test_k8s_example.cpp LABELS slow)
