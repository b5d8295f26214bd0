{{- include "cleave.validate" . }}
apiVersion: v1
kind: ConfigMap
metadata:
  name: {{ include "cleave.fullname" . }}
  labels:
    {{- include "cleave.labels" . | nindent 4 }}
data:
  CLEAVE_HOST: "0.0.0.0"
  CLEAVE_PORT: {{ .Values.containerPort | quote }}
  CLEAVE_STORE: {{ include "cleave.storeUrl" . | quote }}
  {{- if eq .Values.store.type "s3" }}
  {{- with .Values.store.s3.endpoint }}
  CLEAVE_S3_ENDPOINT: {{ . | quote }}
  {{- end }}
  {{- with .Values.store.s3.region }}
  CLEAVE_S3_REGION: {{ . | quote }}
  {{- end }}
  CLEAVE_S3_CREATE_BUCKET: {{ .Values.store.s3.createBucket | quote }}
  {{- end }}
  {{- range $name, $value := .Values.settings }}
  {{- /* YAML numbers arrive as floats: every numeric setting is an integer */}}
  CLEAVE_{{ upper $name }}: {{ (kindIs "float64" $value) | ternary ($value | int64) $value | toString | quote }}
  {{- end }}
