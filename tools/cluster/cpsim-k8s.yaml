# The cpsim pipeline as Kubernetes Jobs on one shared volume (docs/cluster.md).
#   render  Indexed Job, 16 pods: pod I renders shard I/16 into /work/shards/render-I
#   merge   one pod: /work/shards/render-* -> /work/data
#   infer   Indexed Job, 16 pods: pod I infers shard I/16 of /work/data into /work/shards/pred-I
#   eval    one pod: /work/shards/pred-* -> /work/pred, evaluated into /work/report
# Kubernetes has no dependencies between Jobs: render starts at once, the others
# are created suspended and started one after the other, each once the previous
# one completed:
#   kubectl apply -f cpsim-k8s.yaml
#   kubectl wait --for=condition=complete --timeout=48h job/cpsim-render
#   for job in cpsim-merge cpsim-infer cpsim-eval; do
#     kubectl patch job $job --type=merge -p '{"spec":{"suspend":false}}'
#     kubectl wait --for=condition=complete --timeout=48h job/$job
#   done Every pod runs in
# /work with relative paths, so the outputs are byte-identical to one machine
# running the same commands in one folder.
#
# Edit before use: the image (an image with cpsim on PATH: build it from this
# repository with tools/quickstart build), the storage class and size, the scene,
# frame count and seed (the same in render; CPSIM_SHARD_COUNT must equal
# completions), resources (docs/cluster.md gives measured memory per task).
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: cpsim-work
spec:
  accessModes: [ReadWriteMany]  # every pod of every Job mounts it
  resources:
    requests:
      storage: 200Gi  # about 1.7 MB per 600x800 frame (docs/cluster.md)
---
apiVersion: batch/v1
kind: Job
metadata:
  name: cpsim-render
spec:
  completionMode: Indexed  # each pod gets JOB_COMPLETION_INDEX = 0..completions-1
  completions: 16
  parallelism: 16
  backoffLimitPerIndex: 3  # a failed pod is retried with the same index (Kubernetes >= 1.29)
  maxFailedIndexes: 0
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: render
          image: cpsim:latest
          workingDir: /work
          env:
            - name: CPSIM_SHARD_COUNT  # = completions
              value: "16"
          # --resume: a retried pod keeps the frames its predecessor completed.
          command: ["sh", "-c"]
          args:
            - >-
              exec cpsim render --scene mug --frames 100000 --seed 7
              --out shards/render-$JOB_COMPLETION_INDEX --shard auto --resume
              --progress lines --threads 1
          resources:
            requests: {cpu: "1", memory: 512Mi}
            limits: {memory: 1Gi}
          volumeMounts:
            - {name: work, mountPath: /work}
      volumes:
        - name: work
          persistentVolumeClaim: {claimName: cpsim-work}
---
apiVersion: batch/v1
kind: Job
metadata:
  name: cpsim-merge
spec:
  suspend: true  # started by kubectl patch once the previous Job completed
  backoffLimit: 2
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: merge
          image: cpsim:latest
          workingDir: /work
          command: ["sh", "-c"]
          args: ["exec cpsim merge --force --out data shards/render-*"]
          resources:
            requests: {cpu: "1", memory: 1Gi}
            limits: {memory: 2Gi}
          volumeMounts:
            - {name: work, mountPath: /work}
      volumes:
        - name: work
          persistentVolumeClaim: {claimName: cpsim-work}
---
apiVersion: batch/v1
kind: Job
metadata:
  name: cpsim-infer
spec:
  suspend: true  # started by kubectl patch once the previous Job completed
  completionMode: Indexed
  completions: 16
  parallelism: 16
  backoffLimitPerIndex: 3
  maxFailedIndexes: 0
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: infer
          image: cpsim:latest
          workingDir: /work
          env:
            - name: CPSIM_SHARD_COUNT
              value: "16"
          command: ["sh", "-c"]
          args:
            - >-
              exec cpsim infer --data data --out shards/pred-$JOB_COMPLETION_INDEX --shard auto --force
              --heads synthetic:typical --threads 1
          resources:
            requests: {cpu: "1", memory: 1Gi}
            limits: {memory: 2Gi}
          volumeMounts:
            - {name: work, mountPath: /work}
      volumes:
        - name: work
          persistentVolumeClaim: {claimName: cpsim-work}
---
apiVersion: batch/v1
kind: Job
metadata:
  name: cpsim-eval
spec:
  suspend: true  # started by kubectl patch once the previous Job completed
  backoffLimit: 2
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: eval
          image: cpsim:latest
          workingDir: /work
          command: ["sh", "-c"]
          args:
            - >-
              cpsim merge --force --out pred shards/pred-* &&
              exec cpsim eval --data data --pred pred --out report --force
          resources:
            requests: {cpu: "1", memory: 1Gi}
            limits: {memory: 2Gi}
          volumeMounts:
            - {name: work, mountPath: /work}
      volumes:
        - name: work
          persistentVolumeClaim: {claimName: cpsim-work}
