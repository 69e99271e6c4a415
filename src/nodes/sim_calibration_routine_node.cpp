#include "leaf_probe/ros/node_main.h"
#include "leaf_probe/ros/sim/sim_calibration_routine.h"

int main(int argc, char** argv) {
  return leaf_probe::runNode<leaf_probe::SimCalibrationRoutineNode>(argc, argv, "sim_calibration_routine");
}
