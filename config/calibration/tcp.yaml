# TCP (probe tip) calibration, paper Eq. 3; written by calibrate_tcp.
tcp:
  tip_in_flange_m: [0.08832517973, 0.02493436859, 0.251263863]
  standard_error_mm: [0.03723, 0.0291, 0.03528]
  residual_rms_mm: 0.1362
  poses: 8
  source: "simulated calibration routine, session results/calibration/sessions/tcp"
