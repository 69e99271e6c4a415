"""config/rviz/leaf_probe.rviz is YAML rviz can load, with a display for every job_markers namespace
(include/leaf_probe/probing/job_markers.h), blocked edges off, and views that show the arm and the plants."""
import math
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

    def test_every_view_shows_the_arm_and_the_plants(self):
        # The camera of each view (rviz/Orbit: focal point + distance along yaw and pitch) must see the arm and the
        # four pots inside its field of view, with no chamber wall (URDF) between them and the camera.
        views = self.config["Visualization Manager"]["Views"]
        walls = wall_boxes()
        self.assertEqual(len(walls), 3)
        arm = [(0.0, 0.0, 0.2), (0.0, 0.0, 0.9), (-0.4, 0.0, 0.6), (0.4, 0.0, 0.6)]
        pots = [(0.85, y, z) for y in (-0.45, -0.15, 0.15, 0.45) for z in (-0.35, -0.05)]
        names = [v["Name"] for v in views["Saved"]]
        self.assertEqual(len(names), len(set(names)))
        self.assertIn(views["Current"]["Name"], names)
        for view in [views["Current"]] + views["Saved"]:
            with self.subTest(view=view["Name"]):
                self.assertEqual(view["Class"], "rviz/Orbit")
                camera = orbit_camera(view)
                focal = [view["Focal Point"][k] for k in "XYZ"]
                axis = unit([f - c for f, c in zip(focal, camera)])
                half_fov = view.get("Field of View", 0.785398) / 2.0
                for point in arm + pots:
                    ray = unit([q - c for q, c in zip(point, camera)])
                    angle = math.acos(max(-1.0, min(1.0, sum(a * b for a, b in zip(axis, ray)))))
                    self.assertLess(angle, half_fov, "%s: %s outside the view" % (view["Name"], point))
                    for lo, hi in walls:
                        self.assertFalse(segment_hits_box(camera, point, lo, hi),
                                         "%s: a wall hides %s (camera at %s)" % (view["Name"], point,
                                                                                [round(c, 2) for c in camera]))

    def test_a_view_from_the_plant_side_is_saved(self):
        views = self.config["Visualization Manager"]["Views"]
        side = [v for v in views["Saved"] if v["Name"] == "Plant side"]
        self.assertEqual(len(side), 1)
        # Beyond the plants, looking back towards the robot (-x): yaw about 0, the camera inside the back wall.
        self.assertLess(abs(side[0]["Yaw"]), 0.5)
        self.assertGreater(orbit_camera(side[0])[0], 0.85)


def orbit_camera(view):
    d, pitch, yaw = view["Distance"], view["Pitch"], view["Yaw"]
    f = view["Focal Point"]
    return [f["X"] + d * math.cos(pitch) * math.cos(yaw), f["Y"] + d * math.cos(pitch) * math.sin(yaw),
            f["Z"] + d * math.sin(pitch)]


def unit(v):
    n = math.sqrt(sum(x * x for x in v))
    return [x / n for x in v]


def wall_boxes():
    """The chamber's walls from the URDF's comments ("back wall: x 1.35..1.40, y -0.95..0.95, z -0.60..1.00")."""
    urdf = (ROOT / "config/urdf/ur10_leaf_probe.urdf").read_text()
    boxes = []
    num = r"(-?[\d.]+)\.\.(-?[\d.]+)"
    for m in re.finditer(r"wall: x %s, y %s, z %s" % (num, num, num), urdf):
        v = [float(x) for x in m.groups()]
        boxes.append(((v[0], v[2], v[4]), (v[1], v[3], v[5])))
    return boxes


def segment_hits_box(a, b, lo, hi):
    """Slab test: does the segment a-b pass through the box lo-hi?"""
    t0, t1 = 0.0, 1.0
    for i in range(3):
        d = b[i] - a[i]
        if abs(d) < 1e-12:
            if a[i] < lo[i] or a[i] > hi[i]:
                return False
            continue
        u, v = (lo[i] - a[i]) / d, (hi[i] - a[i]) / d
        t0, t1 = max(t0, min(u, v)), min(t1, max(u, v))
        if t0 > t1:
            return False
    return True


if __name__ == "__main__":
    unittest.main()
