"""Every launch file's arguments as `roslaunch --ros-args` shows them to an operator: each documented (doc=), and
only the arguments without a default listed as Required (roslaunch lists an empty default as Required, so an
optional argument that means "none" defaults to "none"). No launch file runs a tool from build/bin directly (an
install or another build folder has none there; scripts/calibrated_urdf finds the tool)."""
import os
import pathlib
import re
import subprocess
import unittest
import xml.etree.ElementTree as ET

ROOT = pathlib.Path(__file__).resolve().parents[2]
LAUNCH = sorted((ROOT / "launch").glob("*.launch"))


def ros_args(path):
    env = dict(os.environ, PATH="/usr/bin:/bin", ROS_PACKAGE_PATH="%s:/usr/share" % ROOT)
    out = subprocess.run(["roslaunch", "--ros-args", str(path)], env=env, capture_output=True, text=True, timeout=60)
    if out.returncode != 0:
        raise AssertionError("roslaunch --ros-args %s: exit %d\n%s%s" % (path.name, out.returncode, out.stdout,
                                                                        out.stderr))
    required, optional, section = {}, {}, None
    for line in out.stdout.splitlines():
        if line.startswith("Required Arguments"):
            section = required
        elif line.startswith("Optional Arguments"):
            section = optional
        elif section is not None and line.startswith("  "):
            m = re.match(r"  (\w+)(?: \(default \"(.*)\"\))?: (.*)$", line)
            if m:
                section[m.group(1)] = m.group(3)
    return required, optional


class LaunchArgsTest(unittest.TestCase):
    def test_every_file_parsed(self):
        self.assertGreaterEqual(len(LAUNCH), 10)
        self.assertIn("sim.launch", [p.name for p in LAUNCH])

    def test_documented_and_required_only_without_default(self):
        for path in LAUNCH:
            with self.subTest(launch=path.name):
                declared = {a.get("name"): a for a in ET.parse(path).getroot().iter("arg") if a.get("value") is None}
                required, optional = ros_args(path)
                self.assertEqual(set(required) | set(optional), set(declared))
                for name, doc in {**required, **optional}.items():
                    self.assertNotEqual(doc, "undocumented", "%s: arg %s has no doc=" % (path.name, name))
                without_default = {n for n, a in declared.items() if a.get("default") is None}
                self.assertEqual(set(required), without_default,
                                 "%s: Required are %s; only args without a default should be" %
                                 (path.name, sorted(required)))

    def test_sim_launch_names_its_ports(self):
        required, optional = ros_args(ROOT / "launch/sim.launch")
        self.assertEqual(required, {})
        self.assertIn("port_base", optional)
        self.assertIn("dashboard", optional["port_base"])
        for name in ("ground_truth_prefix", "time_scale", "scene", "rviz"):
            self.assertIn(name, optional)

    def test_none_means_empty_where_a_node_reads_it(self):
        # A "none" default reaches the node as an empty parameter (what the nodes read as "none").
        env = dict(os.environ, PATH="/usr/bin:/bin", ROS_PACKAGE_PATH="%s:/usr/share" % ROOT)
        out = subprocess.run(["roslaunch", "--dump-params", str(ROOT / "launch/pipeline.launch")], env=env,
                             capture_output=True, text=True, timeout=60)
        self.assertEqual(out.returncode, 0, out.stderr)
        for name in ("instrument_service", "audit_service", "score_service", "world_truth"):
            self.assertIn("/probe_coordinator/%s: ''" % name, out.stdout)
        out = subprocess.run(["roslaunch", "--dump-params", str(ROOT / "launch/pipeline.launch"),
                              "instrument_service:=/lab/trigger"], env=env, capture_output=True, text=True, timeout=60)
        self.assertIn("/probe_coordinator/instrument_service: /lab/trigger", out.stdout)

    def test_no_tool_from_build_bin(self):
        for path in LAUNCH:
            with self.subTest(launch=path.name):
                self.assertNotIn("build/bin", path.read_text())


if __name__ == "__main__":
    unittest.main()
