# A Kubernetes Indexed Job over one manifest: 16 pods, pod i rendering shard i/16
# (--shard auto reads JOB_COMPLETION_INDEX; the count comes from ASHADE_SHARD_COUNT, which
# must equal `completions`). The manifest, its assets and the outputs live on a shared volume.
# When the Job completes:
#   ashade batch /data/manifest.jsonl --out /data/out --merge /data/out/records-*-of-16.jsonl
apiVersion: batch/v1
kind: Job
metadata:
  name: ashade-batch
spec:
  completionMode: Indexed
  completions: 16
  parallelism: 4
  backoffLimitPerIndex: 2
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: ashade
          image: ashade:latest          # deploy/Containerfile
          # Exit 4 means some items failed, each with its record: the pod still succeeded.
          command: ["sh", "-c", "ashade batch /data/manifest.jsonl --out /data/out --shard auto -q || [ $? -eq 4 ]"]
          env:
            - name: ASHADE_SHARD_COUNT
              value: "16"
          resources:
            limits:
              nvidia.com/gpu: 1         # drop for CPU nodes (lavapipe)
          volumeMounts:
            - name: data
              mountPath: /data
      volumes:
        - name: data
          persistentVolumeClaim:
            claimName: ashade-data
