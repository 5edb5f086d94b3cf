# What "mission success" means for the paper's unified mission. Thresholds are data.
- name: mapping
  kind: coverage
  role: inspector
  sensor: scene
  region: zone
  min_coverage: 0.95
  code: CRF-E501
- name: searching
  kind: coverage
  role: searcher
  sensor: infrared
  region: zone
  min_coverage: 95 %
  code: CRF-E502
- name: relaying
  kind: rules
  role: relay
  rules: [3, 4]
  code: CRF-E401
- name: homing
  kind: rules
  role: all
  rules: [7]
  code: CRF-E205
- name: survivors-found
  kind: quality
  role: searcher
  sensor: infrared
  text: survivors detected, reported as a quality figure (not a success condition)
