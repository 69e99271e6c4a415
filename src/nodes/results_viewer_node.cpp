#include "leaf_probe/ros/results_viewer_node.h"
#include "leaf_probe/ros/node_main.h"

int main(int argc, char** argv) {
  return leaf_probe::runNode<leaf_probe::ResultsViewerNode>(argc, argv, "results_viewer");
}
