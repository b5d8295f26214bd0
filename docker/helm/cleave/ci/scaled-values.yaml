# A scaled-out release, rendered and validated by `make deploy-check` (and tests/deploy):
# three replicas, the HPA on, the shared S3 store, the API key from values.
replicaCount: 3
autoscaling:
  enabled: true
  minReplicas: 3
  maxReplicas: 10
  targetCPUUtilizationPercentage: 65
store:
  type: s3
  s3:
    bucket: cleave-artifacts
    prefix: prod
    endpoint: http://minio.storage.svc:9000
    region: eu-west-1
    accessKeyId: example-access-key
    secretAccessKey: example-secret-key
apiKey:
  value: example-api-key
podDisruptionBudget:
  minAvailable: 2
topologySpreadConstraints:
  - maxSkew: 1
    topologyKey: kubernetes.io/hostname
    whenUnsatisfiable: ScheduleAnyway
    labelSelector:
      matchLabels:
        app.kubernetes.io/name: cleave
