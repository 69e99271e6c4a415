# Lockstep simulated time (simulation only): a simulated sensor says how far in simulated time it has delivered its
# data. fake_ur_controller holds /clock so that it runs at most ~lockstep_lead_s ahead of the slowest sensor.
string source            # the sensor node's name, e.g. sim_profilometer
time delivered_until     # every line or frame up to this simulated instant is published
