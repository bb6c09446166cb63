# Vehicle catalog: physical parameter sets of the paper's 10-DOF model (docs/catalogs.md).
# Conventions: primary = one wheelset to its bogie frame; secondary = one bogie to the carbody.
# DR_P = C_P / sqrt(K_P m_b), DR_S = C_S / sqrt(K_S m_C) (paper eq. 12-13). null = not given
# by any source at hand; the prediction model then uses VC = 1 and says so.
schema: trc_monitor/vehicles/1
vehicles:
  isfahan_metro:
    description: Isfahan metro line 1 car (CNR, "Pouzhen"), the field-test train of paper §3
    sources:
      - Sadeghi et al., Table 2 (adapted from CNR CR 2014)
      - Table 6 gives the bogie mass as 5300 kg; Table 2 (kept here) gives 7500 kg
      - Table 2 axle load 14 t is above the empty-car sum (11.1 t); read as the loaded car
    carbody_mass_kg: 21400
    carbody_pitch_inertia_kg_m2: null
    bogie_mass_kg: 7500
    bogie_pitch_inertia_kg_m2: null
    wheelset_mass_kg: 2000          # "wheelset + gear box", Table 2
    primary: {stiffness_n_per_m: 970.0e+3, damping_n_s_per_m: null}
    secondary: {stiffness_n_per_m: 275.0e+3, damping_n_s_per_m: null}
    bogie_half_spacing_m: null
    wheelbase_half_m: 1.1           # wheel base 2.2 m, Table 2
    axle_load_kg: 14000
  tehran_metro:
    description: Tehran metro line 1 car, the §6 field test between Shahid Beheshti and Mosalla
    sources:
      - Sadeghi et al., Table 6 (the paper cites CNR CR 2002 for the rest)
    carbody_mass_kg: 22000
    carbody_pitch_inertia_kg_m2: null
    bogie_mass_kg: 7470
    bogie_pitch_inertia_kg_m2: null
    wheelset_mass_kg: null
    primary: {stiffness_n_per_m: 931.95e+3, damping_n_s_per_m: null}
    secondary: {stiffness_n_per_m: 347.5e+3, damping_n_s_per_m: null}
    bogie_half_spacing_m: null
    wheelbase_half_m: null
    axle_load_kg: null
  chr3:
    description: >-
      CHR3 (CRH3-class high-speed EMU), the reference vehicle of paper §4.2 (DR_P 1.23, DR_S 0.67)
    sources:
      - damping ratios 1.23 and 0.67 - Sadeghi et al. §4.2, after Lei and Wang (2014)
      - masses, inertia, stiffness, geometry - a Chinese high-speed EMU parameter set, Shock and
        Vibration 2020, article 6878252, Table 2 (Lei and Wang's own CHR3 table is not at hand)
      - damping derived here as C = DR sqrt(K m) so that eq. 12-13 give the paper's 1.23 and 0.67;
        the dampers of the same source (10.5 and 25 kN s/m) would give 0.07 and 0.24
    carbody_mass_kg: 44039
    carbody_pitch_inertia_kg_m2: null
    bogie_mass_kg: 2439
    bogie_pitch_inertia_kg_m2: 1846
    wheelset_mass_kg: 1881
    primary: {stiffness_n_per_m: 9.0e+6, damping_n_s_per_m: 182235.2}
    secondary: {stiffness_n_per_m: 0.24e+6, damping_n_s_per_m: 68881.0}
    bogie_half_spacing_m: 8.9
    wheelbase_half_m: 1.25
    axle_load_kg: null
