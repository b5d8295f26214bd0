{{- if include "cleave.ownSecret" . }}
apiVersion: v1
kind: Secret
metadata:
  name: {{ include "cleave.fullname" . }}
  labels:
    {{- include "cleave.labels" . | nindent 4 }}
type: Opaque
data:
  {{- if and .Values.apiKey.value (not .Values.apiKey.existingSecret) }}
  api-key: {{ .Values.apiKey.value | b64enc | quote }}
  {{- end }}
  {{- if and (eq .Values.store.type "s3") (not .Values.store.s3.existingSecret) .Values.store.s3.accessKeyId }}
  AWS_ACCESS_KEY_ID: {{ .Values.store.s3.accessKeyId | b64enc | quote }}
  AWS_SECRET_ACCESS_KEY: {{ .Values.store.s3.secretAccessKey | b64enc | quote }}
  {{- end }}
{{- end }}
