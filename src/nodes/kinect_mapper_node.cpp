#include "leaf_probe/ros/kinect_mapper_node.h"
#include "leaf_probe/ros/node_main.h"

int main(int argc, char** argv) {
  return leaf_probe::runNode<leaf_probe::KinectMapperNode>(argc, argv, "kinect_mapper");
}
