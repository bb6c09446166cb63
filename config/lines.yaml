# Line catalog: ordered segments [start_m, end_m) in chainage metres (docs/catalogs.md).
# Each segment: a track of tracks.yaml and exactly one of severity (low|medium|high),
# max_amplitude_mm, or profile (CSV chainage_m,amplitude_mm relative to this file).
# A hole between two segments must be listed under gaps.
schema: trc_monitor/lines/1
lines:
  isfahan_line1:
    description: >-
      Isfahan metro line 1, Takhti - Imam Hossein, FST-HRF, Km 12+352 - 12+752 (paper §6, the
      Table 7 prediction case)
    sources:
      - Sadeghi et al. §6 (0.4 km in 10 segments; largest amplitude 0.6 mm in segment 9)
      - §3 gives the same 0.4 km as Km 12+329 - 12+729 with the FST track; see isfahan_line1_fst
      - per-segment amplitudes are only in Figure 22(b); the field's 0.6 mm maximum makes every
        segment low severity
    segments:
      - {id: S01, start_m: 12352.0, end_m: 12392.0, track: isfahan_fst_hrf, severity: low}
      - {id: S02, start_m: 12392.0, end_m: 12432.0, track: isfahan_fst_hrf, severity: low}
      - {id: S03, start_m: 12432.0, end_m: 12472.0, track: isfahan_fst_hrf, severity: low}
      - {id: S04, start_m: 12472.0, end_m: 12512.0, track: isfahan_fst_hrf, severity: low}
      - {id: S05, start_m: 12512.0, end_m: 12552.0, track: isfahan_fst_hrf, severity: low}
      - {id: S06, start_m: 12552.0, end_m: 12592.0, track: isfahan_fst_hrf, severity: low}
      - {id: S07, start_m: 12592.0, end_m: 12632.0, track: isfahan_fst_hrf, severity: low}
      - {id: S08, start_m: 12632.0, end_m: 12672.0, track: isfahan_fst_hrf, severity: low}
      - {id: S09, start_m: 12672.0, end_m: 12712.0, track: isfahan_fst_hrf, max_amplitude_mm: 0.6, note: 'largest amplitude of the field (§6)'}
      - {id: S10, start_m: 12712.0, end_m: 12752.0, track: isfahan_fst_hrf, severity: low}
  isfahan_line1_fst:
    description: >-
      Isfahan metro line 1, Takhti - Imam Hossein, FST, Km 12+329 - 12+729 (paper §3, the field
      test that validated the interaction model, Figure 9)
    sources:
      - Sadeghi et al. §3 and Table 1; the profiles are in Figure 5 only, so every segment takes
        the low class that the §6 measurement (0.6 mm) gives the same line
    segments:
      - {id: S01, start_m: 12329.0, end_m: 12369.0, track: isfahan_fst, severity: low}
      - {id: S02, start_m: 12369.0, end_m: 12409.0, track: isfahan_fst, severity: low}
      - {id: S03, start_m: 12409.0, end_m: 12449.0, track: isfahan_fst, severity: low}
      - {id: S04, start_m: 12449.0, end_m: 12489.0, track: isfahan_fst, severity: low}
      - {id: S05, start_m: 12489.0, end_m: 12529.0, track: isfahan_fst, severity: low}
      - {id: S06, start_m: 12529.0, end_m: 12569.0, track: isfahan_fst, severity: low}
      - {id: S07, start_m: 12569.0, end_m: 12609.0, track: isfahan_fst, severity: low}
      - {id: S08, start_m: 12609.0, end_m: 12649.0, track: isfahan_fst, severity: low}
      - {id: S09, start_m: 12649.0, end_m: 12689.0, track: isfahan_fst, severity: low}
      - {id: S10, start_m: 12689.0, end_m: 12729.0, track: isfahan_fst, severity: low}
  tehran_line1:
    description: >-
      Tehran metro line 1, Shahid Beheshti - Mosalla, DFF on CAM, 1 km in 25 segments of 40 m
      (paper §6); the paper gives no chainage, so it runs from 0 m
    sources:
      - Sadeghi et al. §6 (largest amplitude 3 mm in segment 11, medium severity)
      - per-segment amplitudes are only in Figure 22(a); the other segments take the field's
        medium class
    segments:
      - {id: S01, start_m: 0.0, end_m: 40.0, track: tehran_dff, severity: medium}
      - {id: S02, start_m: 40.0, end_m: 80.0, track: tehran_dff, severity: medium}
      - {id: S03, start_m: 80.0, end_m: 120.0, track: tehran_dff, severity: medium}
      - {id: S04, start_m: 120.0, end_m: 160.0, track: tehran_dff, severity: medium}
      - {id: S05, start_m: 160.0, end_m: 200.0, track: tehran_dff, severity: medium}
      - {id: S06, start_m: 200.0, end_m: 240.0, track: tehran_dff, severity: medium}
      - {id: S07, start_m: 240.0, end_m: 280.0, track: tehran_dff, severity: medium}
      - {id: S08, start_m: 280.0, end_m: 320.0, track: tehran_dff, severity: medium}
      - {id: S09, start_m: 320.0, end_m: 360.0, track: tehran_dff, severity: medium}
      - {id: S10, start_m: 360.0, end_m: 400.0, track: tehran_dff, severity: medium}
      - {id: S11, start_m: 400.0, end_m: 440.0, track: tehran_dff, max_amplitude_mm: 3.0, note: 'largest amplitude of the field (§6)'}
      - {id: S12, start_m: 440.0, end_m: 480.0, track: tehran_dff, severity: medium}
      - {id: S13, start_m: 480.0, end_m: 520.0, track: tehran_dff, severity: medium}
      - {id: S14, start_m: 520.0, end_m: 560.0, track: tehran_dff, severity: medium}
      - {id: S15, start_m: 560.0, end_m: 600.0, track: tehran_dff, severity: medium}
      - {id: S16, start_m: 600.0, end_m: 640.0, track: tehran_dff, severity: medium}
      - {id: S17, start_m: 640.0, end_m: 680.0, track: tehran_dff, severity: medium}
      - {id: S18, start_m: 680.0, end_m: 720.0, track: tehran_dff, severity: medium}
      - {id: S19, start_m: 720.0, end_m: 760.0, track: tehran_dff, severity: medium}
      - {id: S20, start_m: 760.0, end_m: 800.0, track: tehran_dff, severity: medium}
      - {id: S21, start_m: 800.0, end_m: 840.0, track: tehran_dff, severity: medium}
      - {id: S22, start_m: 840.0, end_m: 880.0, track: tehran_dff, severity: medium}
      - {id: S23, start_m: 880.0, end_m: 920.0, track: tehran_dff, severity: medium}
      - {id: S24, start_m: 920.0, end_m: 960.0, track: tehran_dff, severity: medium}
      - {id: S25, start_m: 960.0, end_m: 1000.0, track: tehran_dff, severity: medium}
