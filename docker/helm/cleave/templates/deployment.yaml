{{- include "cleave.validate" . }}
{{- $local := eq .Values.store.type "local" }}
{{- $persistent := and $local .Values.store.local.persistence.enabled }}
apiVersion: apps/v1
kind: Deployment
metadata:
  name: {{ include "cleave.fullname" . }}
  labels:
    {{- include "cleave.labels" . | nindent 4 }}
spec:
  {{- if not .Values.autoscaling.enabled }}
  replicas: {{ .Values.replicaCount }}
  {{- end }}
  revisionHistoryLimit: 5
  selector:
    matchLabels:
      {{- include "cleave.selectorLabels" . | nindent 6 }}
  strategy:
    {{- if $persistent }}
    # A ReadWriteOnce store volume can be attached to one pod only: stop the old pod first.
    type: Recreate
    {{- else }}
    type: RollingUpdate
    rollingUpdate:
      maxSurge: 1
      maxUnavailable: 0
    {{- end }}
  template:
    metadata:
      annotations:
        checksum/config: {{ include (print $.Template.BasePath "/configmap.yaml") . | sha256sum }}
        checksum/secret: {{ include (print $.Template.BasePath "/secret.yaml") . | sha256sum }}
        {{- with .Values.podAnnotations }}
        {{- toYaml . | nindent 8 }}
        {{- end }}
      labels:
        {{- include "cleave.labels" . | nindent 8 }}
        {{- with .Values.podLabels }}
        {{- toYaml . | nindent 8 }}
        {{- end }}
    spec:
      serviceAccountName: {{ include "cleave.serviceAccountName" . }}
      automountServiceAccountToken: false
      {{- with .Values.imagePullSecrets }}
      imagePullSecrets:
        {{- toYaml . | nindent 8 }}
      {{- end }}
      securityContext:
        {{- toYaml .Values.podSecurityContext | nindent 8 }}
      terminationGracePeriodSeconds: {{ .Values.terminationGracePeriodSeconds }}
      containers:
        - name: cleave
          image: {{ include "cleave.image" . | quote }}
          imagePullPolicy: {{ .Values.image.pullPolicy }}
          securityContext:
            {{- toYaml .Values.securityContext | nindent 12 }}
          ports:
            - name: http
              containerPort: {{ .Values.containerPort }}
              protocol: TCP
          envFrom:
            - configMapRef:
                name: {{ include "cleave.fullname" . }}
          env:
            - name: NUMBA_CACHE_DIR
              value: /var/cache/cleave/numba
            {{- if or .Values.apiKey.value .Values.apiKey.existingSecret }}
            - name: CLEAVE_API_KEY
              valueFrom:
                secretKeyRef:
                  {{- if .Values.apiKey.existingSecret }}
                  name: {{ .Values.apiKey.existingSecret }}
                  key: {{ .Values.apiKey.existingSecretKey }}
                  {{- else }}
                  name: {{ include "cleave.fullname" . }}
                  key: api-key
                  {{- end }}
            {{- end }}
            {{- if and (eq .Values.store.type "s3") (or .Values.store.s3.existingSecret .Values.store.s3.accessKeyId) }}
            {{- $secret := .Values.store.s3.existingSecret | default (include "cleave.fullname" .) }}
            - name: AWS_ACCESS_KEY_ID
              valueFrom:
                secretKeyRef:
                  name: {{ $secret }}
                  key: AWS_ACCESS_KEY_ID
            - name: AWS_SECRET_ACCESS_KEY
              valueFrom:
                secretKeyRef:
                  name: {{ $secret }}
                  key: AWS_SECRET_ACCESS_KEY
            {{- end }}
            {{- with .Values.extraEnv }}
            {{- toYaml . | nindent 12 }}
            {{- end }}
          {{- with .Values.startupProbe }}
          startupProbe:
            {{- toYaml . | nindent 12 }}
          {{- end }}
          {{- with .Values.livenessProbe }}
          livenessProbe:
            {{- toYaml . | nindent 12 }}
          {{- end }}
          {{- with .Values.readinessProbe }}
          readinessProbe:
            {{- toYaml . | nindent 12 }}
          {{- end }}
          resources:
            {{- toYaml .Values.resources | nindent 12 }}
          volumeMounts:
            - name: tmp
              mountPath: /tmp
            - name: numba-cache
              mountPath: /var/cache/cleave/numba
            {{- if $local }}
            - name: store
              mountPath: {{ .Values.store.local.path }}
            {{- end }}
      volumes:
        - name: tmp
          emptyDir:
            sizeLimit: 256Mi
        # The entrypoint fills it from the image's baked kernels; numba recompiles into it
        # when the node's CPU differs from the build machine's.
        - name: numba-cache
          emptyDir:
            sizeLimit: 256Mi
        {{- if $local }}
        - name: store
          {{- if $persistent }}
          persistentVolumeClaim:
            claimName: {{ .Values.store.local.persistence.existingClaim | default (printf "%s-store" (include "cleave.fullname" .)) }}
          {{- else }}
          emptyDir:
            sizeLimit: {{ .Values.store.local.sizeLimit }}
          {{- end }}
        {{- end }}
      {{- with .Values.nodeSelector }}
      nodeSelector:
        {{- toYaml . | nindent 8 }}
      {{- end }}
      {{- with .Values.affinity }}
      affinity:
        {{- toYaml . | nindent 8 }}
      {{- end }}
      {{- with .Values.tolerations }}
      tolerations:
        {{- toYaml . | nindent 8 }}
      {{- end }}
      {{- with .Values.topologySpreadConstraints }}
      topologySpreadConstraints:
        {{- toYaml . | nindent 8 }}
      {{- end }}
