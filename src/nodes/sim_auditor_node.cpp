#include "leaf_probe/ros/node_main.h"
#include "leaf_probe/ros/sim/sim_auditor.h"

int main(int argc, char** argv) { return leaf_probe::runNode<leaf_probe::SimAuditorNode>(argc, argv, "sim_auditor"); }
