# Everything of a leaf segmentation besides its cloud, segments and candidates (perception/leaf_segmenter.h
# LeafSegmentation): stage times, what was rejected and why, the cloud's measured figures and the parameters used.
# Timings, ms
float64 preprocess_ms
float64 neighbours_ms
float64 normals_ms
float64 region_growing_ms
float64 supervoxels_ms
float64 total_ms
# Rejected region-growing clusters
uint64 rejected_clusters_size
uint64 rejected_clusters_position
uint64 rejected_clusters_shape
uint64 rejected_clusters_soil
# Supervoxels that did not become candidates
uint64 rejected_small_or_rough_supervoxel
uint64 rejected_near_edge
uint64 rejected_rough_patch
uint64 rejected_curved_patch
uint64 rejected_tilted
# Measured on the cloud
bool soil_found
float64 soil_height_m
float64 spacing_m
float64 noise_m
uint64 figure_samples
# Effective parameters
bool auto_resolution
float64 voxel_size_m
int32 normal_neighbours
int32 rg_neighbours
int32 min_cluster_points
int32 max_cluster_points
float64 sv_voxel_resolution_m
float64 sv_seed_resolution_m
int32 sv_min_points
float64 max_plane_rms_m
float64 patch_radius_m
# Why there are no segments or no candidates (empty otherwise), and other findings
string empty_reason
string[] warnings
