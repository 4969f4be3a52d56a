# Kubernetes: the verification suite as an Indexed Job of 4 completions, 4 pods at once.
# Each pod takes its shard from JOB_COMPLETION_INDEX (0..3) and the shard count from
# TRUSSCLIMB_SHARDS, which must equal `completions`. The results go to a shared volume;
# merge them once the Job is complete:
#
#   kubectl wait --for=condition=complete job/trussclimb-verify --timeout=2h
#   trussclimb report merge /results/shard-*.jsonl --junit /results/all.xml
apiVersion: batch/v1
kind: Job
metadata:
  name: trussclimb-verify
spec:
  completionMode: Indexed
  completions: 4
  parallelism: 4
  backoffLimitPerIndex: 0      # a failing shard (a failing case) is not retried
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: verify
          image: registry.example.com/trussclimb:latest   # an image with trussclimb and the trusses
          env:
            - name: TRUSSCLIMB_SHARDS
              value: "4"
          command: ["sh", "-c"]
          args:
            - >
              trussclimb verify /trusses --seeds 1..20 -j 2
              --jsonl /results/shard-$JOB_COMPLETION_INDEX.jsonl
              --record-dir /results/recordings
          resources:
            requests: {cpu: "2", memory: 1Gi}
          volumeMounts:
            - {name: results, mountPath: /results}
      volumes:
        - name: results
          persistentVolumeClaim:
            claimName: trussclimb-results
