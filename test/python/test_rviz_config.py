"""config/rviz/leaf_probe.rviz is YAML rviz can load, with a display for every job_markers namespace
(include/leaf_probe/probing/job_markers.h), blocked edges off, and the plant-side view current."""
import pathlib
import re
import unittest

import yaml

ROOT = pathlib.Path(__file__).resolve().parents[2]


class RvizConfigTest(unittest.TestCase):
    def setUp(self):
        self.config = yaml.safe_load((ROOT / "config/rviz/leaf_probe.rviz").read_text())
        self.displays = {d["Name"]: d for d in self.config["Visualization Manager"]["Displays"]}

    def test_job_markers_display_has_every_namespace(self):
        header = (ROOT / "include/leaf_probe/probing/job_markers.h").read_text()
        namespaces = set(re.findall(r'constexpr const char\* k\w+ = "(\w+)";', header))
        self.assertGreaterEqual(len(namespaces), 10)
        job = [d for d in self.displays.values() if d.get("Marker Topic") == "/job_markers"]
        self.assertEqual(len(job), 1)
        self.assertTrue(job[0]["Enabled"])
        self.assertEqual(set(job[0]["Namespaces"]), namespaces)

    def test_robot_cloud_roadmap_and_blocked_edges_off(self):
        topics = {d.get("Topic") or d.get("Marker Topic"): d for d in self.displays.values()}
        self.assertIn("/chamber_cloud", topics)
        self.assertIn("/prmce_planner/roadmap_markers", topics)
        self.assertIn("rviz/RobotModel", {d["Class"] for d in self.displays.values()})
        planner = topics["/prmce_planner/markers"]
        self.assertFalse(planner["Namespaces"]["blocked_edges"])

    def test_plant_side_view_is_current(self):
        views = self.config["Visualization Manager"]["Views"]
        current = views["Current"]
        self.assertEqual(current["Name"], "Plant side")
        # The camera is beyond the plants (x ~ 0.85 m), looking back towards the robot (-x): yaw about 0.
        self.assertGreater(current["Focal Point"]["X"], 0.5)
        self.assertLess(abs(current["Yaw"]), 0.5)
        self.assertIn("Plant side", [v["Name"] for v in views["Saved"]])


if __name__ == "__main__":
    unittest.main()
