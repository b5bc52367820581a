# The shards of a quadmc campaign as an Indexed Job (Kubernetes 1.29+): pod i runs shard i of
# SHARDS onto the shared volume. Apply it through kustomization.yaml beside it, which sets the
# campaign and the shard count once: `kubectl apply -k deploy/kubernetes`. Alone (`apply -f`) it
# has no ConfigMap and its pods do not start.
#
# The image holds a release build of quadmc on PATH, the campaigns folder as /campaigns, /bin/sh
# and sed (a Debian slim base has both). A pod that fails is retried with the same index up to
# backoffLimitPerIndex times, each try resuming the chunks the earlier ones finished (--resume);
# the other indices go on meanwhile.
apiVersion: batch/v1
kind: Job
metadata:
  name: quadmc-shards
spec:
  completionMode: Indexed
  # placeholders: kustomization.yaml writes SHARDS into both
  completions: 1
  parallelism: 1
  backoffLimitPerIndex: 2
  template:
    spec:
      # backoffLimitPerIndex needs Never: a retried index is a new pod.
      restartPolicy: Never
      containers:
        - name: quadmc
          image: registry.example.org/quadmc:0.1.0
          envFrom:
            - configMapRef:
                name: quadmc-campaign
          env:
            # threads follow the CPU limit
            - name: THREADS
              valueFrom:
                resourceFieldRef:
                  containerName: quadmc
                  resource: limits.cpu
          command: ["/bin/sh", "-c"]
          args:
            - |
              set -eu
              # the folder is named by the campaign's [campaign].name, as `quadmc merge` names its output
              plan=$(quadmc plan "$CAMPAIGN" --shards "$SHARDS")
              name=$(printf '%s\n' "$plan" | sed -n 's/^name=//p')
              exec quadmc run "$CAMPAIGN" --shard "$JOB_COMPLETION_INDEX/$SHARDS" --threads "$THREADS" --out "/reports/shards/$name/shard-$JOB_COMPLETION_INDEX" --resume
          resources:
            requests: { cpu: "4", memory: "1Gi" }
            limits: { cpu: "4", memory: "2Gi" }
          volumeMounts:
            - { name: reports, mountPath: /reports }
      volumes:
        - name: reports
          persistentVolumeClaim: { claimName: quadmc-reports }
