# Default values for the Cleave chart: one replica with a local store. See docs/deploy.md.
#
# Scale-out: a local store is private to its pod, so more than one replica (replicaCount
# > 1, or autoscaling.enabled) needs the shared S3 store: store.type=s3 with a bucket. The
# chart refuses to render otherwise.

# Replicas when autoscaling is off. Above 1 needs store.type=s3.
replicaCount: 1

image:
  repository: cleave
  # Defaults to the chart's appVersion.
  tag: ""
  pullPolicy: IfNotPresent

imagePullSecrets: []
nameOverride: ""
fullnameOverride: ""

serviceAccount:
  create: true
  # Defaults to the release's full name.
  name: ""
  annotations: {}

# Where artifacts (patterns, prepared meshes, results, variants) live.
store:
  # local: a directory in the pod (an emptyDir, or a PersistentVolumeClaim when
  #        store.local.persistence.enabled); for a single replica only.
  # s3:    an S3-compatible bucket shared by every replica (CLEAVE_STORE=s3://bucket/prefix).
  type: local
  local:
    path: /var/lib/cleave/store
    # Size limit of the emptyDir used when persistence is off.
    sizeLimit: 2Gi
    persistence:
      enabled: false
      # Use this claim instead of creating one.
      existingClaim: ""
      storageClass: ""
      accessModes:
        - ReadWriteOnce
      size: 10Gi
  s3:
    bucket: ""
    prefix: cleave
    # CLEAVE_S3_ENDPOINT: http(s)://host:port of an S3-compatible server (MinIO, Ceph, ...);
    # empty for AWS S3 itself.
    endpoint: ""
    # CLEAVE_S3_REGION (empty: us-east-1).
    region: ""
    # CLEAVE_S3_CREATE_BUCKET: create the bucket when it does not exist.
    createBucket: false
    # Credentials (AWS_ACCESS_KEY_ID / AWS_SECRET_ACCESS_KEY): either the name of an
    # existing Secret holding those two keys, or the values themselves (stored in the
    # chart's Secret). Leave all empty to use the pod's own identity (IRSA, instance role:
    # annotate the service account).
    existingSecret: ""
    accessKeyId: ""
    secretAccessKey: ""

# The API key required for writes (CLEAVE_API_KEY). Empty: writes are open.
apiKey:
  value: ""
  # Or an existing Secret and the key that holds it.
  existingSecret: ""
  existingSecretKey: api-key

# Further service settings, as CLEAVE_<NAME> in the ConfigMap (names as in
# service/cleave/api/config.py, lower case). The host, port and store are set by the chart.
settings:
  # Worker threads for CPU-heavy work: match the CPU the pod gets (0 would use every
  # core of the node).
  workers: 2
  # Threads one fracture splits its largest passes over (CLEAVE_ENGINE_THREADS; unset:
  # every core of the node). 1 keeps each request on its own worker thread.
  engine_threads: 2
  queue_size: 16
  retry_after: 2
  max_body_bytes: 67108864
  max_triangles: 1000000
  max_pattern_cells: 5000
  job_history: 1000

# Extra environment variables for the container (a list of EnvVar).
extraEnv: []

containerPort: 8000

service:
  type: ClusterIP
  port: 80
  annotations: {}

resources:
  requests:
    cpu: 1000m
    memory: 512Mi
  limits:
    memory: 2Gi

# The container answers once its start-up (seeding, engine warm-up) is done: seconds with
# the image's baked kernels, a minute or two when the node's CPU needs a recompile.
startupProbe:
  httpGet:
    path: /healthz
    port: http
  periodSeconds: 5
  timeoutSeconds: 3
  failureThreshold: 60
livenessProbe:
  httpGet:
    path: /healthz
    port: http
  periodSeconds: 20
  timeoutSeconds: 5
  failureThreshold: 3
readinessProbe:
  httpGet:
    path: /readyz
    port: http
  periodSeconds: 10
  timeoutSeconds: 5
  failureThreshold: 3

# HorizontalPodAutoscaler on CPU. Needs store.type=s3.
autoscaling:
  enabled: false
  minReplicas: 2
  maxReplicas: 6
  targetCPUUtilizationPercentage: 70

# At most this many pods down at once during voluntary disruptions (node drains). One
# also lets a single-replica release be drained. Set minAvailable instead to use that.
podDisruptionBudget:
  enabled: true
  maxUnavailable: 1
  minAvailable: null

podAnnotations: {}
podLabels: {}

podSecurityContext:
  runAsNonRoot: true
  runAsUser: 10001
  runAsGroup: 10001
  fsGroup: 10001
  seccompProfile:
    type: RuntimeDefault

securityContext:
  allowPrivilegeEscalation: false
  readOnlyRootFilesystem: true
  capabilities:
    drop:
      - ALL

terminationGracePeriodSeconds: 30

nodeSelector: {}
tolerations: []
affinity: {}
# Spread replicas over nodes, e.g.
# - maxSkew: 1
#   topologyKey: kubernetes.io/hostname
#   whenUnsatisfiable: ScheduleAnyway
#   labelSelector:
#     matchLabels:
#       app.kubernetes.io/name: cleave
topologySpreadConstraints: []
