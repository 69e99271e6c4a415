# /sim_world/applied: a sim node took the blocks of /sim_world/blocks `generation` into its world (or could not).
string node
uint32 generation
bool success
string message
