# Probe specifications (paper, introduction). approach_angle_deg: between the probe axis and the leaf plane
# (90 = perpendicular, allowed 30..90); standoff_m: tip-to-leaf distance along the probe axis (0..0.1 m);
# dwell_s: measurement time once in place; footprint_diameter_m: the leaf area the instrument covers (the leaf
# segmenter needs a flat patch this wide plus a margin, away from the leaf edge: segment_leaves --probe NAME).
probes:
  raman_6mm:          # BaySpec Agility Raman probe, 6 mm focal-length lens
    approach_angle_deg: 90.0
    standoff_m: 0.006
    dwell_s: 2.0
    footprint_diameter_m: 0.006   # probe tip window at the 6 mm focus
  raman_15mm:         # the same probe with the 15 mm lens
    approach_angle_deg: 90.0
    standoff_m: 0.015
    dwell_s: 2.0
    footprint_diameter_m: 0.015   # wider cone at the 15 mm focus
  mini_pam_clip:      # WALZ MINI-PAM-II fluorimeter, standard leaf clip geometry
    approach_angle_deg: 60.0
    standoff_m: 0.008
    dwell_s: 1.0
    footprint_diameter_m: 0.020   # clip jaws (estimate; check the clip model in use)
