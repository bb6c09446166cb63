# The paper's second parametric study (§4.2): suspension damping on the Table 5 tracks.
# trc study config/studies/sec42_damping.yaml --out study_sec42
schema: trc_monitor/app/study/1
name: sec42_damping
description: >-
  Sadeghi et al. §4.2: primary and secondary damping ratios of CHR3 each from 0 to twice the
  reference (phi -100 % to +100 %, Figure 18), the other at its reference, on the soft, medium
  and hard tracks of Table 5, at 50, 75 and 100 km/h
sources:
  - Sadeghi et al. §4.2, Table 5, Figures 15-18; reference DR_P 1.23, DR_S 0.67
  - the severity is not stated for §4.2; medium is used
  - "Table 5 gives pad and layer levels only: the subgrade is Table 3 'medium' and the base
    structure Table 1's (isfahan_fst), as in sec41_track.yaml"
vehicle: chr3
structure_track: isfahan_fst
length_m: 100.0
seeds: 3
speeds_kmh: [50, 75, 100]
severities: [medium]
tracks:
  - {label: table5_soft, rail_pad: soft, resilient_layer: pu_soft, subgrade: medium}
  - {label: table5_medium, rail_pad: medium, resilient_layer: pu_hard, subgrade: medium}
  - {label: table5_hard, rail_pad: hard, resilient_layer: cam_soft, subgrade: medium}
damping:
  primary_dr: [0.0, 0.3075, 0.615, 0.9225, 1.23, 1.5375, 1.845, 2.1525, 2.46]
  secondary_dr: [0.0, 0.1675, 0.335, 0.5025, 0.67, 0.8375, 1.005, 1.1725, 1.34]
