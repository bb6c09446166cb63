# Track catalog (docs/catalogs.md has every unit conversion).
#   rail pad: N/m per rail seat.
#   resilient layer, subgrade: N/m per metre of track under one rail (N/m^2).
#   The prediction model (eq. 16) takes both in MN/m: divide by 1e6.
# Beams in `structure` are per rail: half of the slab or base width.
schema: trc_monitor/tracks/1
levels:                         # Table 3 (the paper prints MN/m)
  rail_pad_n_per_m: {soft: 15.0e+6, medium: 150.0e+6, hard: 500.0e+6}
  resilient_layer_n_per_m2: {pu_soft: 5.0e+6, pu_hard: 200.0e+6, cam_soft: 900.0e+6,
                             cam_hard: 5.0e+9}
  subgrade_n_per_m2: {soft: 20.0e+6, medium: 60.0e+6, hard: 120.0e+6}
tracks:
  isfahan_fst:
    description: Isfahan metro line 1 floating slab track, Sylomer SR 18 mat (paper §3, Table 1)
    sources:
      - Sadeghi et al., Table 1
      - resilient layer 14.5 MN/m per m as Table 6 - E_dyn / t x B/2 = 2.8e5 / 0.025 x 1.3 = 14.56
        MN/m per m; Table 1's 11648000 N/m^3 x 1.3 m would give 15.14
    rail_pad_stiffness_n_per_m: 150.0e+6
    resilient_layer_stiffness_n_per_m2: 14.5e+6
    subgrade_stiffness_n_per_m2: 131.0e+6
    structure: &isfahan_structure
      rail: {flexural_rigidity_n_m2: 3819900.0, mass_kg_per_m: 49.69}        # S49
      fastening_spacing_m: 0.6
      rail_pad_damping_n_s_per_m: 3.0e+4
      slab: {flexural_rigidity_n_m2: 2.42667e+8, mass_kg_per_m: 1300.0}      # 35 GPa, 1.3 x 0.4 m
      resilient_layer: {stiffness_n_per_m2: 14.5e+6, damping_n_s_per_m2: 316613.7}  # 243549 x 1.3
      base: {flexural_rigidity_n_m2: 9.6525e+7, mass_kg_per_m: 975.0}        # 33 GPa, 1.3 x 0.3 m
      subgrade: {stiffness_n_per_m2: 131.0e+6, damping_n_s_per_m2: 7.7e+4}   # as printed
  isfahan_fst_hrf:
    description: Isfahan metro line 1 floating slab track with high-resilience fastener (§6)
    sources:
      - Sadeghi et al., Table 6 (rail pad 15.6 MN/m, resilient layer 14.5 MN/m)
      - structure as isfahan_fst (Table 1); only the fastener differs
    rail_pad_stiffness_n_per_m: 15.6e+6
    resilient_layer_stiffness_n_per_m2: 14.5e+6
    subgrade_stiffness_n_per_m2: 131.0e+6
    structure: *isfahan_structure
  tehran_dff:
    description: Tehran metro line 1 direct fixation fastening on a CAM layer (§6)
    sources:
      - Sadeghi et al., Table 6 (the rest is in Sadeghi et al. 2016b, not at hand)
      - "structure: ESTIMATED for the synthetic recordings of bags/, not measured. §6 gives only
        the layers (rail, concrete slab, CAM, tunnel lining). Rail UIC60 (EN 13674-1: I = 3055
        cm^4, 60.21 kg/m; E = 210 GPa). Slab and lining: the Isfahan per-rail widths (1.3 m)
        with a 0.3 m slab and a 0.3 m lining. CAM: the Table 6 stiffness with the Isfahan
        layer's damping per area. Subgrade under the lining: Table 3 'hard' (120 MN/m^2), with
        the Isfahan subgrade damping."
    rail_pad_stiffness_n_per_m: 120.0e+6
    resilient_layer_stiffness_n_per_m2: 900.0e+6
    subgrade_stiffness_n_per_m2: 120.0e+6
    structure:
      rail: {flexural_rigidity_n_m2: 6415500.0, mass_kg_per_m: 60.21}        # UIC60
      fastening_spacing_m: 0.6
      rail_pad_damping_n_s_per_m: 3.0e+4
      slab: {flexural_rigidity_n_m2: 1.02375e+8, mass_kg_per_m: 975.0}       # 35 GPa, 1.3 x 0.3 m
      resilient_layer: {stiffness_n_per_m2: 900.0e+6, damping_n_s_per_m2: 316613.7}
      base: {flexural_rigidity_n_m2: 9.6525e+7, mass_kg_per_m: 975.0}        # 33 GPa, 1.3 x 0.3 m
      subgrade: {stiffness_n_per_m2: 120.0e+6, damping_n_s_per_m2: 7.7e+4}
  table4_case01:
    description: Table 4 case 1, Soft rail pad on PU-Soft resilient layer
    sources: ['Sadeghi et al., Table 3 and Table 4']
    rail_pad_level: soft
    resilient_layer_level: pu_soft
  table4_case02:
    description: Table 4 case 2, Soft rail pad on PU-Hard resilient layer
    sources: ['Sadeghi et al., Table 3 and Table 4']
    rail_pad_level: soft
    resilient_layer_level: pu_hard
  table4_case03:
    description: Table 4 case 3, Soft rail pad on CAM-Soft resilient layer
    sources: ['Sadeghi et al., Table 3 and Table 4']
    rail_pad_level: soft
    resilient_layer_level: cam_soft
  table4_case04:
    description: Table 4 case 4, Soft rail pad on CAM-Hard resilient layer
    sources: ['Sadeghi et al., Table 3 and Table 4']
    rail_pad_level: soft
    resilient_layer_level: cam_hard
  table4_case05:
    description: Table 4 case 5, Medium rail pad on PU-Soft resilient layer
    sources: ['Sadeghi et al., Table 3 and Table 4']
    rail_pad_level: medium
    resilient_layer_level: pu_soft
  table4_case06:
    description: Table 4 case 6, Medium rail pad on PU-Hard resilient layer
    sources: ['Sadeghi et al., Table 3 and Table 4']
    rail_pad_level: medium
    resilient_layer_level: pu_hard
  table4_case07:
    description: Table 4 case 7, Medium rail pad on CAM-Soft resilient layer
    sources: ['Sadeghi et al., Table 3 and Table 4']
    rail_pad_level: medium
    resilient_layer_level: cam_soft
  table4_case08:
    description: Table 4 case 8, Medium rail pad on CAM-Hard resilient layer
    sources: ['Sadeghi et al., Table 3 and Table 4']
    rail_pad_level: medium
    resilient_layer_level: cam_hard
  table4_case09:
    description: Table 4 case 9, Hard rail pad on PU-Soft resilient layer
    sources: ['Sadeghi et al., Table 3 and Table 4']
    rail_pad_level: hard
    resilient_layer_level: pu_soft
  table4_case10:
    description: Table 4 case 10, Hard rail pad on PU-Hard resilient layer
    sources: ['Sadeghi et al., Table 3 and Table 4']
    rail_pad_level: hard
    resilient_layer_level: pu_hard
  table4_case11:
    description: Table 4 case 11, Hard rail pad on CAM-Soft resilient layer
    sources: ['Sadeghi et al., Table 3 and Table 4']
    rail_pad_level: hard
    resilient_layer_level: cam_soft
  table4_case12:
    description: Table 4 case 12, Hard rail pad on CAM-Hard resilient layer
    sources: ['Sadeghi et al., Table 3 and Table 4']
    rail_pad_level: hard
    resilient_layer_level: cam_hard
  table5_soft:
    description: Table 5 soft slab track (CRTS II, the §4.2 damping study)
    sources: ['Sadeghi et al., Table 5']
    rail_pad_level: soft
    resilient_layer_level: pu_soft
  table5_medium:
    description: Table 5 medium slab track (CRTS II, the §4.2 damping study)
    sources: ['Sadeghi et al., Table 5']
    rail_pad_level: medium
    resilient_layer_level: pu_hard
  table5_hard:
    description: Table 5 hard slab track (CRTS II, the §4.2 damping study)
    sources: ['Sadeghi et al., Table 5']
    rail_pad_level: hard
    resilient_layer_level: cam_soft
