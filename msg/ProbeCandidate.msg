# A probing target: the point closest to a low-RMS supervoxel centroid and the fitted plane normal (base_link).
uint32 plant_id
uint32 segment_id
geometry_msgs/Point position
geometry_msgs/Vector3 normal
float64 rms_m                 # plane-fit RMS of the supervoxel (paper)
uint64 supervoxel_points
# Probe-scale patch around the position (perception/leaf_segmenter.h ProbeTarget)
float64 patch_radius_m        # largest radius (>= the required one) over which it stays flat to the RMS limit
float64 patch_rms_m           # at the required radius
float64 patch_curvature_per_m # largest principal curvature at the required radius
float64 edge_distance_m       # to the segment's edge, along the surface
float64 score                 # ranking (larger is better: large, flat, central)
