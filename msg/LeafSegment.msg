# A smooth leaf segment from region growing (base_link).
uint32 plant_id
uint32 id
uint32 points
float64 area_m2
geometry_msgs/Point centroid
float64 length_m              # 4 sigma along the first principal axis
float64 width_m               # 4 sigma along the second
float64 elongation            # length / width
int32[] indices               # into the voxelised cloud of the answer (SegmentLeaves.voxel_cloud)
