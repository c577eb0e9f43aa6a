# The shared volume store: content-addressed files written by atomic rename, so every replica
# may read and write it at once (needs a ReadWriteMany class: NFS, CephFS, EFS, Filestore...).
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: haze-store
spec:
  accessModes: [ReadWriteMany]
  resources:
    requests: {storage: 50Gi}
