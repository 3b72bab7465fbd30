# `feri batch` as a Kubernetes Indexed Job: 8 pods, pod I renders shard I/8 of the manifest
# (rows I, I+8, ...). JOB_COMPLETION_INDEX is set by Kubernetes in every pod of an Indexed
# Job. The manifest, its FAP files, faces and outputs live on a volume every pod mounts at
# /data (a ReadWriteMany claim, here feri-data); photos are fitted once into /data/faces and
# shared. Each pod appends to /data/jobs.shard-I-of-8.results.jsonl. A pod that fails or is
# evicted is retried and renders only what its shard has not finished.
#
#   kubectl apply -f k8s-indexed-job.yaml
#   kubectl wait --for=condition=complete --timeout=24h job/feri-batch
#   cat /data/jobs.shard-*-of-8.results.jsonl > results.jsonl
#
# The image is any Debian 12 image with feri's package installed
# (cpack -G DEB --config build/CPackConfig.cmake, then apt-get install ./feri_*.deb).
# Keep completions and the /8 of --shard equal.
apiVersion: batch/v1
kind: Job
metadata:
  name: feri-batch
spec:
  completionMode: Indexed
  completions: 8
  parallelism: 8
  backoffLimit: 16
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: feri
          image: feri:0.1.0
          command: ["sh", "-c"]
          args:
            - exec feri batch /data/jobs.tsv --shard "$JOB_COMPLETION_INDEX/8" --jobs 2 --fit-cache /data/faces -q
          resources:
            requests:
              cpu: "2"
              memory: 2Gi
            limits:
              cpu: "2"
              memory: 2Gi
          volumeMounts:
            - name: data
              mountPath: /data
      volumes:
        - name: data
          persistentVolumeClaim:
            claimName: feri-data
