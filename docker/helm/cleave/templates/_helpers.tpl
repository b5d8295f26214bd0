{{/* The chart's name. */}}
{{- define "cleave.name" -}}
{{- default .Chart.Name .Values.nameOverride | trunc 63 | trimSuffix "-" }}
{{- end }}

{{/* The release's full name (used for every object). */}}
{{- define "cleave.fullname" -}}
{{- if .Values.fullnameOverride }}
{{- .Values.fullnameOverride | trunc 63 | trimSuffix "-" }}
{{- else }}
{{- $name := default .Chart.Name .Values.nameOverride }}
{{- if contains $name .Release.Name }}
{{- .Release.Name | trunc 63 | trimSuffix "-" }}
{{- else }}
{{- printf "%s-%s" .Release.Name $name | trunc 63 | trimSuffix "-" }}
{{- end }}
{{- end }}
{{- end }}

{{- define "cleave.chart" -}}
{{- printf "%s-%s" .Chart.Name .Chart.Version | replace "+" "_" | trunc 63 | trimSuffix "-" }}
{{- end }}

{{/* The standard labels on every object. */}}
{{- define "cleave.labels" -}}
helm.sh/chart: {{ include "cleave.chart" . }}
{{ include "cleave.selectorLabels" . }}
app.kubernetes.io/version: {{ .Values.image.tag | default .Chart.AppVersion | quote }}
app.kubernetes.io/component: api
app.kubernetes.io/part-of: cleave
app.kubernetes.io/managed-by: {{ .Release.Service }}
{{- end }}

{{/* The labels that select the release's pods. */}}
{{- define "cleave.selectorLabels" -}}
app.kubernetes.io/name: {{ include "cleave.name" . }}
app.kubernetes.io/instance: {{ .Release.Name }}
{{- end }}

{{- define "cleave.serviceAccountName" -}}
{{- if .Values.serviceAccount.create }}
{{- default (include "cleave.fullname" .) .Values.serviceAccount.name }}
{{- else }}
{{- default "default" .Values.serviceAccount.name }}
{{- end }}
{{- end }}

{{- define "cleave.image" -}}
{{- printf "%s:%s" .Values.image.repository (.Values.image.tag | default .Chart.AppVersion) }}
{{- end }}

{{/* CLEAVE_STORE for the chosen store. */}}
{{- define "cleave.storeUrl" -}}
{{- if eq .Values.store.type "s3" }}
{{- printf "s3://%s/%s" .Values.store.s3.bucket (.Values.store.s3.prefix | trimAll "/") | trimSuffix "/" }}
{{- else }}
{{- .Values.store.local.path }}
{{- end }}
{{- end }}

{{/* Whether the chart's Secret holds anything (the API key or S3 credentials). */}}
{{- define "cleave.ownSecret" -}}
{{- if or (and .Values.apiKey.value (not .Values.apiKey.existingSecret)) (and (eq .Values.store.type "s3") (not .Values.store.s3.existingSecret) .Values.store.s3.accessKeyId) }}true{{ end }}
{{- end }}

{{/*
Refuse settings that cannot work. A local store is private to its pod: every replica
would see its own artifacts only (a pattern created through one replica would be unknown
to the next), so several replicas, or the autoscaler, need the shared S3 store.
*/}}
{{- define "cleave.validate" -}}
{{- $type := .Values.store.type }}
{{- if not (has $type (list "local" "s3")) }}
{{- fail (printf "store.type must be \"local\" or \"s3\", not %q" $type) }}
{{- end }}
{{- if and (ne $type "s3") (or (gt (int .Values.replicaCount) 1) .Values.autoscaling.enabled) }}
{{- fail "replicaCount > 1 or autoscaling.enabled needs the shared S3 store: a local store is private to each pod. Set store.type=s3 and store.s3.bucket (see docs/deploy.md, \"Scale out\")." }}
{{- end }}
{{- if and (eq $type "s3") (not .Values.store.s3.bucket) }}
{{- fail "store.type=s3 needs store.s3.bucket" }}
{{- end }}
{{- if and (eq $type "s3") (not .Values.store.s3.existingSecret) (or .Values.store.s3.accessKeyId .Values.store.s3.secretAccessKey) (not (and .Values.store.s3.accessKeyId .Values.store.s3.secretAccessKey)) }}
{{- fail "store.s3.accessKeyId and store.s3.secretAccessKey go together (or use store.s3.existingSecret)" }}
{{- end }}
{{- if and .Values.autoscaling.enabled (gt (int .Values.autoscaling.minReplicas) (int .Values.autoscaling.maxReplicas)) }}
{{- fail "autoscaling.minReplicas is above autoscaling.maxReplicas" }}
{{- end }}
{{- end }}
