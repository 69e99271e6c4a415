#include "leaf_probe/ros/accuracy_runner_node.h"
#include "leaf_probe/ros/node_main.h"

int main(int argc, char** argv) {
  return leaf_probe::runNode<leaf_probe::AccuracyRunnerNode>(argc, argv, "accuracy_runner");
}
