#include "leaf_probe/ros/calibration_routine_node.h"
#include "leaf_probe/ros/node_main.h"

int main(int argc, char** argv) {
  return leaf_probe::runNode<leaf_probe::CalibrationRoutineNode>(argc, argv, "calibration_routine");
}
