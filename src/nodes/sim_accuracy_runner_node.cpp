#include "leaf_probe/ros/node_main.h"
#include "leaf_probe/ros/sim/sim_accuracy_runner.h"

int main(int argc, char** argv) {
  return leaf_probe::runNode<leaf_probe::SimAccuracyRunnerNode>(argc, argv, "sim_accuracy_runner");
}
