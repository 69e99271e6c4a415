"""scripts/report on a small synthetic results folder of known content: the HTML and every PNG are written, the
printed Table 4 and Table 5 match the numbers fed in, and the outlier move is flagged."""
import csv
import html
import math
import os
import pathlib
import re
import sqlite3
import struct
import subprocess
import sys
import tempfile
import unittest

ROOT = pathlib.Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "scripts" / "report"
STUDY_TOOL = ROOT / os.environ.get("BUILD_DIR", "build") / "bin" / "study"

# Columns in a different order than the job writes them, plus one the report does not know: it reads by name.
COLUMNS = ["plant", "segment", "candidate", "outcome", "reason", "visit_order", "target_x_m", "target_y_m",
           "target_z_m", "normal_x", "normal_y", "normal_z", "q1", "q2", "q3", "q4", "q5", "q6", "connect_ms",
           "search_ms", "smoothing_ms", "total_ms", "tool_travel_m", "elbow_travel_m", "position_error_m",
           "angle_error_deg", "probe", "time_utc"]

# Probed moves: (plant, segment, candidate, connect, search, smoothing, tool m, elbow m, position error m, deg).
PROBED = [
    (0, 0, 0, 1.0, 0.10, 2.0, 0.80, 0.30, 0.0010, 0.5),
    (0, 1, 2, 2.0, 0.20, 4.0, 1.00, 0.40, 0.0020, 1.0),
    (1, 0, 0, 3.0, 0.30, 6.0, 0.90, 0.35, 0.0030, 1.5),
    (1, 1, 1, 4.0, 0.40, 8.0, 6.40, 0.50, 0.0040, 2.0),  # the outlier: 6.4 m of tool travel
    (1, 2, 0, 5.0, 0.50, 10.0, 1.10, 0.45, 0.0050, 2.5),
]


def mean_sd(values):
    m = sum(values) / len(values)
    return m, math.sqrt(sum((v - m) ** 2 for v in values) / (len(values) - 1))


def write_segments_pcd(path, points):
    header = ("# .PCD v0.7\nVERSION 0.7\nFIELDS x y z segment\nSIZE 4 4 4 4\nTYPE F F F I\nCOUNT 1 1 1 1\n"
              f"WIDTH {len(points)}\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {len(points)}\nDATA binary\n")
    with open(path, "wb") as f:
        f.write(header.encode("ascii"))
        for x, y, z, s in points:
            f.write(struct.pack("<fffi", x, y, z, s))


def make_folder(folder):
    rows = []
    for plant, seg, cand, c, s, sm, tool, elbow, pos, ang in PROBED:
        rows.append({"plant": plant, "segment": seg, "candidate": cand, "outcome": "probed",
                     "reason": "probed; planned path of 3 waypoints", "connect_ms": c, "search_ms": s,
                     "smoothing_ms": sm, "total_ms": c + s + sm, "tool_travel_m": tool, "elbow_travel_m": elbow,
                     "position_error_m": pos, "angle_error_deg": ang, "target_x_m": 0.8 + 0.3 * plant,
                     "target_y_m": 0.05 * seg, "target_z_m": 0.1})
    # Failures are not moves: they count in the outcomes, not in Table 4 or 5 (huge values would show).
    rows.append({"plant": 0, "segment": 2, "candidate": 1, "outcome": "no_path",
                 "reason": "goal not connected: no roadmap node reachable (4 probing poses tried)",
                 "connect_ms": 900.0, "search_ms": 0, "smoothing_ms": 0, "total_ms": 900.0, "tool_travel_m": 0,
                 "elbow_travel_m": 0})
    rows.append({"plant": 0, "segment": 2, "candidate": 3, "outcome": "unreachable",
                 "reason": "unreachable: no IK solution within the joint limits for any of 36 probe poses",
                 "connect_ms": 0, "search_ms": 0, "smoothing_ms": 0, "total_ms": 0, "tool_travel_m": 0,
                 "elbow_travel_m": 0})
    with open(folder / "probe_attempts.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=COLUMNS)
        w.writeheader()
        for i, r in enumerate(rows):
            full = {k: "" for k in COLUMNS}
            full.update({k: str(v) for k, v in r.items()})
            full.update({"normal_z": "1", "normal_x": "0", "normal_y": "0", "visit_order": str(i),
                         "probe": "raman_6mm", "time_utc": "2026-12-23T10:00:%02d.500Z" % (10 + i)})
            w.writerow(full)
    # Two plants, a few segments each, some rejected points.
    with open(folder / "segments.csv", "w") as f:
        f.write("plant,segment,points,area_m2,centroid_x_m,centroid_y_m,centroid_z_m\n")
        for plant, n in ((0, 3), (1, 3)):
            for s in range(n):
                f.write(f"{plant},{s},100,0.0001,{0.8 + 0.3 * plant},{0.05 * s},0.1\n")
    with open(folder / "candidates.csv", "w") as f:
        f.write("plant,segment,candidate,x_m,y_m,z_m,normal_x,normal_y,normal_z,rms_m,supervoxel_points\n")
        f.write("0,0,0,0.8,0.0,0.1,0.2,0.1,0.97,0.0002,50\n0,1,2,0.8,0.05,0.1,0,0,1,0.0003,50\n")
        f.write("0,2,1,0.8,0.1,0.1,0,0,1,0.0001,50\n0,2,3,0.81,0.1,0.1,0,0,1,0.0001,50\n")
        f.write("1,0,0,1.1,0.0,0.1,0,0,1,0.0001,50\n1,1,1,1.1,0.05,0.1,0,0,1,0.0001,50\n")
        f.write("1,2,0,1.1,0.1,0.1,0,0,1,0.0001,50\n")
    for plant in (0, 1):
        points = []
        for s in range(-1, 3):
            for k in range(60):
                points.append((0.8 + 0.3 * plant + 0.001 * (k % 10), 0.05 * s + 0.001 * (k // 10), 0.1, s))
        write_segments_pcd(folder / f"plant_{plant}_segments.pcd", points)
    (folder / "summary.json").write_text(
        '{"segments": 6, "segments_probed": 5, "run_s": 12.5, "audit": {"paths": 15, "colliding_paths": 0}, '
        '"world": {"tcp_error_mm": 3.83275, "kinect_error_deg": 0.828641, "start_delay_s": 0.004, '
        '"controller_accel_mps2": null, "controller": "fake_ur_controller"}, '
        '"calibration": {"files": ["/x/config/calibration/tcp.yaml", "/x/config/calibration/kinect_handeye.yaml"], '
        '"cad": false, "tcp_error_mm": 0.0963497}, '
        '"warnings": ["plant 1: pass 2 still 412 lines short after 2 retries", "instrument <failed> on plant 0"]}\n')
    (folder / "job_identity.yaml").write_text('configuration: "6eef86a85af193f6"\nprobe: "raman_6mm"\n'
                                              'world: "mockup_four_plants (simulated, node suite)"\n'
                                              'job_id: "20261223T100000Z-2e02"\n'
                                              'started_utc: "2026-12-23T10:00:00.125Z"\n')
    (folder / "job.log").write_text("2026-12-23T10:00:00.200Z [    0.1 s] roadmap: 5000 nodes\n"
                                    "2026-12-23T10:04:24.000Z [  263.9 s] transport: done\n")


class ReportTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory(prefix="leaf_probe_report_test_")
        cls.folder = pathlib.Path(cls.tmp.name)
        make_folder(cls.folder)
        cls.proc = subprocess.run([sys.executable, str(SCRIPT), str(cls.folder)], capture_output=True, text=True,
                                 timeout=300)

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def test_exits_cleanly(self):
        self.assertEqual(self.proc.returncode, 0, self.proc.stderr)

    def test_writes_self_contained_html_and_every_png(self):
        names = ["fig10_plant_0.png", "fig10_plant_1.png", "planning_time.png", "travel_per_move.png",
                 "probing_error.png", "outcomes_per_segment.png"]
        for name in names:
            data = (self.folder / name).read_bytes()
            self.assertEqual(data[:8], b"\x89PNG\r\n\x1a\n", name)
            self.assertGreater(len(data), 2000, name)
        text = (self.folder / "report.html").read_text()
        self.assertEqual(text.count("data:image/png;base64,"), len(names))
        self.assertNotRegex(text, r'src="(?!data:)', "every image is embedded")
        self.assertNotIn("<script", text)

    def table_line(self, name):
        for line in self.proc.stdout.splitlines():
            if line.strip().startswith(name):
                return [float(v) for v in line[len(line) - len(line.lstrip()) + len(name):].split()]
        self.fail(f"no line '{name}' in:\n{self.proc.stdout}")

    def test_table4_is_mean_and_sd_of_the_probed_moves(self):
        columns = {"Connecting to roadmap": 3, "A* graph search": 4, "Path smoothing": 5}
        paper = {"Connecting to roadmap": (138.6, 52.3), "A* graph search": (1.2, 0.4),
                 "Path smoothing": (276.5, 320.2), "Complete motion planning": (416.3, 355.6)}
        for name, col in columns.items():
            m, sd = mean_sd([p[col] for p in PROBED])
            values = self.table_line(name)
            self.assertAlmostEqual(values[0], m, places=3, msg=name)
            self.assertAlmostEqual(values[1], sd, places=3, msg=name)
            self.assertEqual(tuple(values[2:]), paper[name])
        m, sd = mean_sd([p[3] + p[4] + p[5] for p in PROBED])
        values = self.table_line("Complete motion planning")
        self.assertAlmostEqual(values[0], m, places=3)
        self.assertAlmostEqual(values[1], sd, places=3)

    def test_table5_is_mean_and_sd_of_tool_and_elbow_travel(self):
        for name, col, paper in (("Tool", 6, (1.06, 0.20)), ("Elbow", 7, (0.92, 0.18))):
            m, sd = mean_sd([p[col] for p in PROBED])
            values = self.table_line(name)
            self.assertAlmostEqual(values[0], m, places=3, msg=name)
            self.assertAlmostEqual(values[1], sd, places=3, msg=name)
            self.assertEqual(tuple(values[2:]), paper)

    def test_the_long_move_and_only_it_is_flagged(self):
        lines = self.proc.stdout.splitlines()
        head = [i for i, line in enumerate(lines) if line.startswith("Outliers: ")]
        self.assertEqual(len(head), 1, self.proc.stdout)
        self.assertTrue(lines[head[0]].startswith("Outliers: 1 ("), lines[head[0]])
        self.assertRegex(lines[head[0] + 1], r"^  row +4  plant 1 segment 1 +tool 6\.40 m > 2\.00$")
        self.assertEqual(len(lines), head[0] + 2, "one line per outlier, nothing else flagged")
        text = (self.folder / "report.html").read_text()
        flagged = re.findall(r'<tr class="outlier">(.*?)</tr>', text)
        self.assertEqual(len(flagged), 1)
        self.assertIn("<td>4</td>", flagged[0])
        self.assertIn(html.escape("tool 6.40 m > 2.00"), flagged[0])  # 3 x median 1.0 = 3.0 > 2 m: 2 m applies

    def test_world_and_calibration_are_tables_not_json(self):
        text = (self.folder / "report.html").read_text()
        self.assertNotIn("{&quot;", text)  # no JSON object dumped into a cell
        self.assertNotIn('{"', text)
        world = text[text.index("<h2>World"):]
        world = world[:world.index("</table>")]
        self.assertIn("<td>tcp error</td><td>3.83275</td><td>mm</td>", world)
        self.assertIn("<td>kinect error</td><td>0.828641</td><td>deg</td>", world)
        self.assertIn("<td>start delay</td><td>0.004</td><td>s</td>", world)
        self.assertIn("<td>controller accel</td><td>-</td><td>m/s^2</td>", world)
        calibration = text[text.index("<h2>Calibration"):]
        calibration = calibration[:calibration.index("</table>")]
        self.assertIn("<td>files</td><td>tcp.yaml, kinect_handeye.yaml</td>", calibration)
        self.assertIn("<td>cad</td><td>no</td>", calibration)

    def test_summary_has_scene_probe_date_and_clock_times(self):
        text = (self.folder / "report.html").read_text()
        summary = text[text.index("<h2>Summary"):]
        summary = summary[:summary.index("</table>")]
        self.assertIn("<td>scene</td><td>mockup_four_plants (simulated, node suite)</td>", summary)
        self.assertIn("<td>probe</td><td>raman_6mm</td>", summary)
        self.assertIn("<td>date (UTC)</td><td>2026-12-23</td>", summary)
        self.assertIn("<td>started (UTC)</td><td>2026-12-23T10:00:00.125Z</td>", summary)
        self.assertIn("<td>ended (UTC)</td><td>2026-12-23T10:04:24.000Z</td>", summary)

    def test_warnings_come_first(self):
        text = (self.folder / "report.html").read_text()
        self.assertIn("Degraded: 2 warnings", text)
        self.assertLess(text.index("Degraded: 2 warnings"), text.index("<h2>Summary"))
        self.assertIn("<li>plant 1: pass 2 still 412 lines short after 2 retries</li>", text)
        self.assertIn("<li>instrument &lt;failed&gt; on plant 0</li>", text, "escaped")

    def test_attempts_have_target_position_and_time(self):
        text = (self.folder / "report.html").read_text()
        self.assertIn("<th>time (UTC)</th>", text)
        self.assertIn("<th>target x, y, z (m)</th>", text)
        # The first probed row: plant 0 segment 0 at (0.8, 0.0, 0.1), the first attempt's time.
        self.assertRegex(text, r'<tr class="probed"><td>1</td><td>2026-12-23T10:00:10.500Z</td><td>0</td><td>0</td>'
                               r'<td>0</td><td>0.800, 0.000, 0.100</td><td>probed</td>')

    def test_every_attempt_is_a_row_of_the_html_table(self):
        text = (self.folder / "report.html").read_text()
        self.assertEqual(len(re.findall(r'<tr class="(probed|no_path|unreachable|outlier)">', text)),
                         len(PROBED) + 2)
        self.assertIn("goal not connected", text)


class ReportWithoutSegmentationTest(unittest.TestCase):
    """A folder with only the attempts log (a job interrupted before segmentation was written, an older job):
    the report still comes out, and says what is missing."""

    def test_reports_without_top_views(self):
        with tempfile.TemporaryDirectory(prefix="leaf_probe_report_test_") as tmp:
            folder = pathlib.Path(tmp)
            make_folder(folder)
            for p in list(folder.glob("plant_*")) + [folder / "segments.csv", folder / "candidates.csv",
                                                     folder / "summary.json"]:
                p.unlink()
            run = subprocess.run([sys.executable, str(SCRIPT), str(folder)], capture_output=True, text=True,
                                 timeout=300)
            self.assertEqual(run.returncode, 0, run.stderr)
            text = (folder / "report.html").read_text()
            self.assertIn("no Figure 10 top views", text)
            self.assertFalse(list(folder.glob("fig10_*.png")))

    def test_a_folder_without_attempts_is_an_error(self):
        with tempfile.TemporaryDirectory(prefix="leaf_probe_report_test_") as tmp:
            run = subprocess.run([sys.executable, str(SCRIPT), tmp], capture_output=True, text=True, timeout=300)
            self.assertEqual(run.returncode, 1)
            self.assertIn("probe_attempts.csv", run.stderr)


class ReportWithStudyTest(unittest.TestCase):
    """A job that wrote to a study (job_identity.yaml names it): the report plots each leaf's scalar over the study's
    jobs and lists every leaf with its stable id, the jobs that saw and probed it and the value per job."""

    # leaf -> {job: chlorophyll index} (job 2 saw leaf 2 but could not probe it; leaf 3 is new in job 2)
    VALUES = {1: {1: 1.25, 2: 1.5}, 2: {1: 2.0}, 3: {2: 0.75}}

    def make_study(self, path):
        init = subprocess.run([str(STUDY_TOOL), "init", str(path), "--chamber", "test_chamber"], capture_output=True,
                              text=True, timeout=60)
        self.assertEqual(init.returncode, 0, init.stderr)
        db = sqlite3.connect(path)
        with db:
            db.execute("INSERT INTO plants (id, label, species, pot_x_m, pot_y_m, pot_z_m) "
                       "VALUES (1, 'pot A', 'maize', 0.8, 0.0, -0.3)")
            for job, started in ((1, "2026-12-01T08:00:00.000Z"), (2, "2026-12-02T08:00:00.000Z")):
                db.execute("INSERT INTO jobs (id, job_id, config_hash, started_utc, status) VALUES (?, ?, 'h', ?, "
                           "'done')", (job, f"day-{job}", started))
            db.execute("INSERT INTO leaves VALUES (1, 1, 1, 2, 'active'), (2, 1, 1, 2, 'active'), "
                       "(3, 1, 2, 2, 'active')")
            seen = {(1, 1), (1, 2), (2, 1), (2, 2), (3, 2)}
            for leaf, job in sorted(seen):
                db.execute("INSERT INTO observations (job, leaf_id, plant_id, segment_id, centroid_x_m, centroid_y_m, "
                           "centroid_z_m, normal_x, normal_y, normal_z, area_m2) VALUES (?, ?, 1, ?, 0, 0, 0, 0, 0, "
                           "1, 0.001)", (job, leaf, leaf))
            attempt = 0
            for leaf, by_job in self.VALUES.items():
                for job, value in by_job.items():
                    attempt += 1
                    db.execute("INSERT INTO attempts (id, job, plant_id, leaf_id, segment_id, candidate_id, outcome, "
                               "time_utc) VALUES (?, ?, 1, ?, ?, 0, 'probed', '2026-12-01T08:10:00Z')",
                               (attempt, job, leaf, leaf))
                    db.execute("INSERT INTO measurements (id, attempt_id, instrument, point_count, x_values, y_values, "
                               "time_utc) VALUES (?, ?, 'sim', 0, x'', x'', '2026-12-01T08:10:01Z')",
                               (attempt, attempt))
                    db.execute("INSERT INTO measurement_scalars VALUES (?, 'chlorophyll_index', ?)", (attempt, value))
            db.execute("INSERT INTO attempts (id, job, plant_id, leaf_id, segment_id, candidate_id, outcome, time_utc) "
                       "VALUES (99, 2, 1, 2, 2, 0, 'unreachable', '2026-12-02T08:10:00Z')")
        db.close()

    def test_series_figure_and_per_leaf_table(self):
        if not STUDY_TOOL.exists():
            self.fail(f"{STUDY_TOOL} is not built (scripts/build)")
        with tempfile.TemporaryDirectory(prefix="leaf_probe_report_study_") as tmp:
            folder = pathlib.Path(tmp) / "job"
            folder.mkdir()
            make_folder(folder)
            study = pathlib.Path(tmp) / "chamber.sqlite"
            self.make_study(study)
            with open(folder / "job_identity.yaml", "a") as f:
                f.write(f'study: "{study}"\n')
            run = subprocess.run([sys.executable, str(SCRIPT), str(folder)], capture_output=True, text=True,
                                 timeout=300)
            self.assertEqual(run.returncode, 0, run.stderr)
            self.assertTrue((folder / "study_series.png").stat().st_size > 1000)
            text = (folder / "report.html").read_text()
            self.assertIn("Study: every leaf across 2 jobs", text)
            rows = {}
            section = text[text.index("Study: every leaf"):]
            section = section[:section.index("</table>")]
            for row in re.findall(r"<tr[^>]*>(.*?)</tr>", section, re.S):
                cells = [html.unescape(c) for c in re.findall(r"<td[^>]*>(.*?)</td>", row, re.S)]
                if cells:
                    rows[int(cells[0])] = cells
            self.assertEqual(sorted(rows), [1, 2, 3])
            self.assertEqual(rows[1][3:], ["2/2", "2/2", "1.250", "1.500"])
            self.assertEqual(rows[2][3:], ["2/2", "1/2", "2.000", "seen"], "seen on day 2, not probed")
            self.assertEqual(rows[3][3:], ["1/2", "1/2", "-", "0.750"], "new on day 2")


if __name__ == "__main__":
    unittest.main()
