#include "leaf_probe/ros/node_main.h"
#include "leaf_probe/ros/sim/fake_ur_controller_ros.h"

int main(int argc, char** argv) {
  return leaf_probe::runNode<leaf_probe::FakeUrControllerRos>(argc, argv, "fake_ur_controller");
}
