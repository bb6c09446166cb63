# The paper's first parametric study (§4.1): track stiffness, severity and speed.
# trc study config/studies/sec41_track.yaml --out study_sec41 [--seeds 1]
schema: trc_monitor/app/study/1
name: sec41_track
description: >-
  Sadeghi et al. §4.1: 3 rail pads x 4 resilient layers x 3 subgrades (Table 3, the Table 4
  combinations for every subgrade), FRA high, medium and low severity, 10-100 km/h, CHR3
sources:
  - Sadeghi et al. §4.1, Tables 3 and 4 (levels in config/tracks.yaml)
  - "the beams and damping of the base structure are Table 1's (isfahan_fst): §4.1 does not give
    the structure it varied, and Table 1 is the structure its model was validated on"
vehicle: chr3
structure_track: isfahan_fst
length_m: 100.0
seeds: 3
speeds_kmh: [10, 20, 30, 40, 50, 60, 70, 80, 90, 100]
severities: [high, medium, low]
rail_pads: [soft, medium, hard]
resilient_layers: [pu_soft, pu_hard, cam_soft, cam_hard]
subgrades: [soft, medium, hard]
