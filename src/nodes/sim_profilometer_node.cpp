#include "leaf_probe/ros/node_main.h"
#include "leaf_probe/ros/sim/sim_sensors.h"

int main(int argc, char** argv) {
  return leaf_probe::runNode<leaf_probe::SimProfilometer>(argc, argv, "sim_profilometer");
}
