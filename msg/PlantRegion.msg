# One plant found by k-means in the chamber cloud: an axis-aligned box in base_link; its top face is the scan region.
uint32 id
geometry_msgs/Point min_corner
geometry_msgs/Point max_corner
uint32 points
geometry_msgs/Point centroid
