# The merge of a quadmc campaign's shards into /reports/<campaign name>. Created suspended with the
# shards (kubectl apply -k deploy/kubernetes) and started once they have all completed:
#
#   kubectl wait --for=condition=complete job/quadmc-shards --timeout=24h
#   kubectl patch job quadmc-merge --type=merge -p '{"spec":{"suspend":false}}'
#
# Every shard 0..SHARDS-1 is named, not globbed: a missing shard stops the merge (exit 2) rather
# than merging part of the campaign.
apiVersion: batch/v1
kind: Job
metadata:
  name: quadmc-merge
spec:
  suspend: true
  backoffLimit: 1
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: merge
          image: registry.example.org/quadmc:0.1.0
          envFrom:
            - configMapRef:
                name: quadmc-campaign
          command: ["/bin/sh", "-c"]
          args:
            - |
              set -eu
              plan=$(quadmc plan "$CAMPAIGN" --shards "$SHARDS")
              name=$(printf '%s\n' "$plan" | sed -n 's/^name=//p')
              set --
              k=0
              while [ "$k" -lt "$SHARDS" ]; do
                set -- "$@" "/reports/shards/$name/shard-$k"
                k=$((k + 1))
              done
              exec quadmc merge "$@" --out "/reports/$name"
          resources:
            requests: { cpu: "1", memory: "1Gi" }
            limits: { cpu: "2", memory: "2Gi" }
          volumeMounts:
            - { name: reports, mountPath: /reports }
      volumes:
        - name: reports
          persistentVolumeClaim: { claimName: quadmc-reports }
