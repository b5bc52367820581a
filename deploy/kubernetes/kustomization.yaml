# A quadmc campaign on Kubernetes 1.29 or later (backoffLimitPerIndex, beta and on by default since
# 1.29), with kubectl 1.29 or later (its built-in kustomize):
#
#   kubectl apply -k deploy/kubernetes                                   # volume, shards, merge (suspended)
#   kubectl wait --for=condition=complete job/quadmc-shards --timeout=24h
#   kubectl patch job quadmc-merge --type=merge -p '{"spec":{"suspend":false}}'
#   kubectl wait --for=condition=complete job/quadmc-merge --timeout=1h
#
# The campaign and its shard count are set here and only here: SHARDS becomes the Indexed Job's
# completions and parallelism (the replacements below) and reaches every pod as an environment
# variable, so pod i runs shard i/SHARDS. Keep SHARDS at most the campaign's chunk count
# (`quadmc plan <campaign.toml>` prints it; 2000 samples / 250 = 8 here), or the pods exit 2.
# docs/campaigns.md says what to do when a shard fails.
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
resources:
  - pvc.yaml
  - indexed-job.yaml
  - merge-job.yaml
configMapGenerator:
  - name: quadmc-campaign
    literals:
      # a campaign file in the image
      - CAMPAIGN=/campaigns/payload_robustness.toml
      - SHARDS=8
generatorOptions:
  # One stable name that both Jobs read; the Jobs are recreated anyway when it changes.
  disableNameSuffixHash: true
replacements:
  # completions must be a literal in the Job; copy it from the ConfigMap (kustomize keeps the
  # target's integer type).
  - source:
      kind: ConfigMap
      name: quadmc-campaign
      fieldPath: data.SHARDS
    targets:
      - select:
          kind: Job
          name: quadmc-shards
        fieldPaths:
          - spec.completions
          - spec.parallelism
