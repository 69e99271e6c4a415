# /sim_world/blocks (latched, simulation only): every block of the simulated world. The sim nodes that render or
# score the scene (sim_kinect, sim_profilometer, sim_auditor) replace their scene's blocks by these and answer on
# /sim_world/applied with the same generation. Published by sim_world only; the pipeline never subscribes.
uint32 generation
SimBlock[] blocks
