# A quadmc campaign as a Kubernetes Indexed Job: pod i runs shard i of `completions`.
#
#   kubectl apply -f deploy/kubernetes/indexed-job.yaml
#   # when the job has completed, merge the shards (from a pod that mounts the same volume):
#   quadmc merge /reports/shards/payload_robustness/shard-* --out /reports/payload_robustness
#
# The image holds a release build of quadmc and the campaigns folder; /reports is a shared volume
# (ReadWriteMany). A pod that is evicted restarts with the same index and resumes its chunks.
apiVersion: batch/v1
kind: Job
metadata:
  name: quadmc-payload-robustness
spec:
  completionMode: Indexed
  completions: 8
  parallelism: 8
  backoffLimitPerIndex: 2
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: quadmc
          image: registry.example.org/quadmc:0.1.0
          command: ["/bin/sh", "-c"]
          args:
            - >-
              quadmc run /campaigns/payload_robustness.toml
              --shard "${JOB_COMPLETION_INDEX}/8"
              --threads 4
              --out "/reports/shards/payload_robustness/shard-${JOB_COMPLETION_INDEX}"
              --resume
          resources:
            requests: { cpu: "4", memory: "1Gi" }
            limits: { cpu: "4", memory: "2Gi" }
          volumeMounts:
            - { name: reports, mountPath: /reports }
      volumes:
        - name: reports
          persistentVolumeClaim: { claimName: quadmc-reports }
