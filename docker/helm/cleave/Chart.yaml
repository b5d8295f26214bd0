apiVersion: v2
name: cleave
description: Cleave, the fracture-pattern HTTP service (precomputed Voronoi patterns cut into closed fragments)
type: application
version: 0.1.0
appVersion: "0.1.0"
kubeVersion: ">=1.25.0-0"
keywords:
  - fracture
  - voronoi
  - games
