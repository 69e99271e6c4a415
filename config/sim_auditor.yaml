# sim_auditor (sim area, docs/sim.md): the contact audit of the simulated arm's TRUE executed motion (the fake
# controller's joint states) against the true scene, and the probe's true error. Units in key names.
sim_auditor:
  max_step_m: 0.003          # interpolation: no box corner or DH origin moves more between two checks
  surface_spacing_m: 0.004   # points sampled on every true surface (leaves, stems, pots, walls)
  standstill_rad_s: 0.002    # every joint slower than this: the arm stands still
  standstill_s: 0.1          # a motion ends after standing still this long
  history_s: 120.0           # true samples kept to score a probe after the fact
  max_contacts: 50           # contacts kept with their description (all are counted)
