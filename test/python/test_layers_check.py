"""scripts/checks/layers fails on an include outside the declared area graph, on a product area that links the
simulation, on a product node that includes the simulation's ROS code and on product code that includes a
simulation message or service header (leaf_probe/Sim*.h); it passes the same tree without them."""
import os
import pathlib
import subprocess
import tempfile
import unittest

ROOT = pathlib.Path(__file__).resolve().parents[2]
CMAKE = """
set(PRODUCT_AREAS common geometry perception probing)
set(SIM_AREAS sim)
set(LEAF_PROBE_DEPS_geometry leaf_probe_common)
set(LEAF_PROBE_DEPS_perception leaf_probe_common leaf_probe_geometry pcl_common)
set(LEAF_PROBE_DEPS_probing leaf_probe_perception
                            leaf_probe_common)
set(LEAF_PROBE_DEPS_sim leaf_probe_probing embree)
set(LEAF_PROBE_SIM_NODES sim_world)
"""


class LayersCheckTest(unittest.TestCase):
    def tree(self, files):
        root = pathlib.Path(tempfile.mkdtemp())
        (root / "CMakeLists.txt").write_text(CMAKE)
        for path, text in files.items():
            (root / path).parent.mkdir(parents=True, exist_ok=True)
            (root / path).write_text(text)
        return root

    def run_check(self, root):
        env = dict(os.environ, LEAF_PROBE_LAYERS_ROOT=str(root))
        return subprocess.run([str(ROOT / "scripts/checks/layers"), "no_build"], env=env, capture_output=True,
                              text=True)

    CLEAN = {
        "src/probing/job.cpp": '#include "leaf_probe/geometry/obb.h"\n#include "leaf_probe/probing/job.h"\n',
        "include/leaf_probe/sim/world.h": '#include "leaf_probe/probing/job.h"\n',
        "src/ros/node.cpp": '#include "leaf_probe/probing/job.h"\n',
        "src/ros/sim/sim_world.cpp": '#include "leaf_probe/sim/world.h"\n#include "leaf_probe/ros/node.h"\n',
        "src/nodes/sim_world_node.cpp": '#include "leaf_probe/ros/sim/sim_world.h"\n',
        "src/nodes/mapper_node.cpp": '#include "leaf_probe/ros/mapper.h"\n',
    }

    def test_clean_tree_passes(self):
        r = self.run_check(self.tree(self.CLEAN))
        self.assertEqual(r.returncode, 0, r.stdout + r.stderr)

    def test_include_outside_the_graph_fails(self):
        files = dict(self.CLEAN)
        files["src/perception/cloud.cpp"] = '#include "leaf_probe/probing/job.h"\n'  # perception does not link probing
        r = self.run_check(self.tree(files))
        self.assertEqual(r.returncode, 1)
        self.assertIn("src/perception/cloud.cpp: includes leaf_probe/probing/", r.stdout)

    def test_product_code_including_the_simulation_fails(self):
        files = dict(self.CLEAN)
        files["src/ros/node.cpp"] = '#include "leaf_probe/sim/world.h"\n'
        files["src/nodes/mapper_node.cpp"] = '#include "leaf_probe/ros/sim/sim_world.h"\n'
        r = self.run_check(self.tree(files))
        self.assertEqual(r.returncode, 1)
        self.assertIn("src/ros/node.cpp: includes leaf_probe/sim/", r.stdout)
        self.assertIn("src/nodes/mapper_node.cpp: includes leaf_probe/ros/sim/", r.stdout)

    # The simulation's generated message and service headers (msg/sim/, srv/sim/) where they belong: simulation
    # code, a simulation node, tests; the product's own message headers anywhere above the core.
    SIM_MESSAGES = {
        "src/ros/sim/sim_auditor.cpp": '#include <leaf_probe/SimAuditReport.h>\n#include "leaf_probe/ros/node.h"\n',
        "include/leaf_probe/ros/sim/sim_world.h": '#include <leaf_probe/SimBlocks.h>\n',
        "src/nodes/sim_world_node.cpp": '#include <leaf_probe/SimAuditReport.h>\n',
        "test/integration/audit_itest.cpp": '#include <leaf_probe/SimAuditReport.h>\n',
        "src/ros/node.cpp": '#include <leaf_probe/PlanPath.h>\n#include "leaf_probe/probing/job.h"\n',
        "src/ros/sim/sim_accuracy_runner.cpp": ('#include <leaf_probe/SimPlaceBlock.h>\n'
                                                '#include <leaf_probe/SimScoreProbe.h>\n'),
    }

    def test_simulation_messages_in_simulation_code_pass(self):
        r = self.run_check(self.tree(dict(self.CLEAN, **self.SIM_MESSAGES)))
        self.assertEqual(r.returncode, 0, r.stdout + r.stderr)

    def test_product_code_including_a_simulation_message_fails(self):
        files = dict(self.CLEAN, **self.SIM_MESSAGES)
        files["src/ros/node.cpp"] = '#include <leaf_probe/PlanPath.h>\n#include <leaf_probe/SimAuditReport.h>\n'
        files["include/leaf_probe/ros/mapper.h"] = '#include "leaf_probe/SimBlocks.h"\n'
        files["src/nodes/mapper_node.cpp"] = '#include <leaf_probe/SimAuditReport.h>\n'
        # No product node is a client of the simulation: its truth comes in through ros/sim/ (sim_accuracy_runner).
        files["src/ros/accuracy_runner_node.cpp"] = '#include <leaf_probe/SimPlaceBlock.h>\n'
        r = self.run_check(self.tree(files))
        self.assertEqual(r.returncode, 1)
        for line in ("src/ros/node.cpp: includes leaf_probe/SimAuditReport.h",
                     "include/leaf_probe/ros/mapper.h: includes leaf_probe/SimBlocks.h",
                     "src/nodes/mapper_node.cpp: includes leaf_probe/SimAuditReport.h",
                     "src/ros/accuracy_runner_node.cpp: includes leaf_probe/SimPlaceBlock.h"):
            self.assertIn(line, r.stdout)
        self.assertNotIn("sim_accuracy_runner", r.stdout)
        self.assertIn("4 layer violation(s)", r.stdout)

    def test_product_area_linking_the_simulation_fails(self):
        root = self.tree(self.CLEAN)
        (root / "CMakeLists.txt").write_text(CMAKE + "set(LEAF_PROBE_DEPS_perception leaf_probe_common leaf_probe_sim)\n")
        r = self.run_check(root)
        self.assertEqual(r.returncode, 1)
        self.assertIn("the product area perception links the simulation area(s) sim", r.stdout)


if __name__ == "__main__":
    unittest.main()
