# The shared folder of the shards and the merge: every shard pod writes
# /reports/shards/<campaign name>/shard-K, the merge reads them all and writes /reports/<campaign name>.
# Pods on different nodes mount it at once, so it must be ReadWriteMany (NFS, CephFS, Azure Files,
# EFS, Filestore, ...); the default storage class of many clusters offers only ReadWriteOnce.
# Deleting the Jobs keeps it: a shard run again resumes from the chunks it holds.
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: quadmc-reports
spec:
  accessModes:
    - ReadWriteMany
  # storageClassName: nfs-client   # a class of your cluster that offers ReadWriteMany
  resources:
    requests:
      storage: 10Gi
