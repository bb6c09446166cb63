# Settings of the full interaction model (trc simulate, interaction_sim) and the vehicle values
# the catalogs lack. Every estimate carries its reason; docs/interaction-model.md has the rest.
schema: trc_monitor/simulation/1
settings:
  dt_s: 1.5625e-3             # 1/640 s; halving it changes W_z by < 1 % (test)
  elements_per_spacing: 1     # one element per fastening spacing; halving changes W_z < 1 %
  ring_gap_m: 30.0            # fast solver: free track between rear and front wheel round
                              # the ring; doubling it changes W_z by < 1 % (test)
  settle_m: 30.0              # results start after this distance (static start, ramp-in)
  ramp_m: 20.0                # the irregularity fades in over this distance
  margin_m: 12.0              # reference solver: track beyond the wheels at each end
  sponge_m: 12.0              # reference solver: absorbing zone at each end
  wheel_radius_m: 0.42        # Hertz constant (Zhai's formula)
vehicles:
  isfahan_metro:
    carbody_pitch_inertia_kg_m2: 9.6e+5
    bogie_pitch_inertia_kg_m2: 3.0e+3
    bogie_half_spacing_m: 7.85
    primary_damping_n_s_per_m: 1.3e+4
    secondary_damping_n_s_per_m: 1.55e+4
    reasons:
      - carbody pitch inertia - a uniform 23 m box of 21400 kg, M L^2 / 12 (estimate)
      - bogie pitch inertia - 7500 kg over a 2.2 m wheelbase, M (2.2^2 + 0.6^2) / 12 ~ 3.2e3 (estimate)
      - bogie centres 15.7 m apart, the usual figure for a 22-23 m metro car (estimate)
      - dampers - a damping ratio of about 0.2 on the carbody and 0.15 on the bogie with the
        Table 2 springs (estimate; the paper gives no damping)
  tehran_metro:
    carbody_pitch_inertia_kg_m2: 9.9e+5
    bogie_pitch_inertia_kg_m2: 3.0e+3
    wheelset_mass_kg: 2000
    bogie_half_spacing_m: 7.85
    wheelbase_half_m: 1.1
    primary_damping_n_s_per_m: 1.3e+4
    secondary_damping_n_s_per_m: 1.55e+4
    reasons:
      - the Tehran car is taken as the Isfahan car's geometry and dampers; only masses and
        springs are from Table 6 (estimate)
  chr3:
    carbody_pitch_inertia_kg_m2: 2.3e+6
    reasons:
      - carbody pitch inertia - a uniform 25 m box of 44039 kg, M L^2 / 12 (estimate)
