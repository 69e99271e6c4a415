# A rigid box of the simulated world (scene YAML `blocks` entry, docs/sim.md): `size_m` along its own axes,
# centred at `centre_m` (base_link), turned by `rpy_deg` (URDF convention, R = Rz Ry Rx).
string name
geometry_msgs/Vector3 size_m
geometry_msgs/Point centre_m
geometry_msgs/Vector3 rpy_deg
