#include "leaf_probe/ros/ur_driver_node.h"
#include "leaf_probe/ros/node_main.h"

int main(int argc, char** argv) { return leaf_probe::runNode<leaf_probe::UrDriverNode>(argc, argv, "ur_driver"); }
