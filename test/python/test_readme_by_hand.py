"""The README's by-hand commands (between its `by-hand: begin` and `by-hand: end` markers) as a new operator runs
them: in a clean environment (env -i, PATH=/usr/bin:/bin, nothing sourced), from the checkout's root, the README's
own lines. What the test changes, and only that: its own ports (ROS master, port_base), a high time scale, no rviz,
a one-plant scene with a reduced job (roadmap 1500 nodes, 2 candidates per segment, no report), its own results
folder; the README's optional [...] arguments are dropped. A README that drifts (another command, a missing
source line) breaks the test."""
import os
import pathlib
import re
import shutil
import subprocess
import tempfile
import unittest

ROOT = pathlib.Path(__file__).resolve().parents[2]
MASTER_PORT = 23311
PORT_BASE = 23402
DEVEL = ROOT / os.environ.get("BUILD_DIR", "build") / "devel" / "setup.bash"


def by_hand_lines():
    text = (ROOT / "README.md").read_text()
    m = re.search(r"<!-- by-hand: begin.*?-->\s*```bash\n(.*?)```\s*<!-- by-hand: end -->", text, re.S)
    if not m:
        raise AssertionError("README.md has no by-hand block between <!-- by-hand: begin --> and <!-- by-hand: end -->")
    lines = []
    for line in m.group(1).splitlines():
        line = re.sub(r"\s+#.*$", "", line).strip()
        if line:
            lines.append(line)
    return lines


def clean_env(home):
    return {"HOME": str(home), "PATH": "/usr/bin:/bin", "ROS_MASTER_URI": "http://127.0.0.1:%d" % MASTER_PORT,
            "ROS_HOME": str(home / "ros_home")}


def run_clean(script, home, timeout):
    return subprocess.run(["env", "-i"] + ["%s=%s" % kv for kv in clean_env(home).items()] + ["bash", "-c", script],
                          cwd=ROOT, capture_output=True, text=True, timeout=timeout)


@unittest.skipUnless(DEVEL.is_file(), "not built (scripts/build)")
class ReadmeByHandTest(unittest.TestCase):
    def setUp(self):
        self.home = pathlib.Path(tempfile.mkdtemp(prefix="leaf_probe_readme_"))
        self.lines = by_hand_lines()

    def tearDown(self):
        shutil.rmtree(self.home, ignore_errors=True)

    def test_the_block_is_source_launch_run_job(self):
        self.assertEqual(len(self.lines), 3, self.lines)
        self.assertIn("source build/devel/setup.bash", self.lines[0])
        self.assertTrue(self.lines[1].startswith("roslaunch leaf_probe sim.launch"), self.lines[1])
        self.assertTrue(self.lines[2].startswith("scripts/run_job "), self.lines[2])

    def test_the_source_line_lets_roslaunch_find_the_package(self):
        # Without it the launch file is not found (the README's first line is what makes it work).
        out = run_clean("roslaunch --ros-args leaf_probe sim.launch", self.home, 60)
        self.assertNotEqual(out.returncode, 0)
        out = run_clean(self.lines[0] + "\nroslaunch --ros-args leaf_probe sim.launch", self.home, 60)
        self.assertEqual(out.returncode, 0, out.stdout + out.stderr)
        self.assertIn("port_base", out.stdout)

    def test_run_job_works_without_sourcing(self):
        out = run_clean("scripts/run_job --help", self.home, 60)
        self.assertEqual(out.returncode, 0, out.stdout + out.stderr)
        self.assertIn("results_dir", out.stdout)
        self.assertNotIn("ModuleNotFoundError", out.stderr)

    def test_a_job_by_hand(self):
        source, launch, run_job = self.lines
        results = self.home / "run1"
        launch = launch.rstrip("&").strip()
        self.assertIn("time_scale:=", launch)
        launch = re.sub(r"time_scale:=\S+", "time_scale:=10", launch)
        launch = re.sub(r"rviz:=\S+", "rviz:=false", launch)
        launch = launch.replace("roslaunch ", "roslaunch -p %d " % MASTER_PORT, 1)
        launch += (" port_base:=%d scene:=%s roadmap_nodes:=1500 max_candidates_per_segment:=2 report:=false" %
                   (PORT_BASE, ROOT / "test/data/scene_one_plant.yaml"))
        run_job = re.sub(r"\s*\[[^\]]*\]", "", run_job)  # the optional arguments
        words = run_job.split()
        self.assertEqual(len(words), 2, run_job)
        run_job = "%s %s --plants 1 --timeout 900" % (words[0], results)
        script = "\n".join([
            source,
            "%s >%s 2>&1 &" % (launch, self.home / "launch.log"),
            "launch=$!",
            "%s; rc=$?" % run_job,
            "kill -INT $launch; wait $launch",
            "exit $rc",
        ])
        out = run_clean(script, self.home, 1200)
        log = (self.home / "launch.log").read_text() if (self.home / "launch.log").exists() else ""
        self.assertIn(out.returncode, (0, 4), "exit %d\n%s\n%s\nlaunch log tail:\n%s" %
                      (out.returncode, out.stdout, out.stderr, log[-3000:]))
        self.assertNotIn("RLException", log)
        self.assertTrue((results / "summary.json").is_file())
        self.assertIn("results in %s" % results, out.stdout)
        # The terminal: one line per finished segment, numbered as the files number them (plant 0 only here).
        outcomes = re.findall(r"^\[\d\d:\d\d:\d\dZ [ +\d.]+ s\] plant (\d+) seg (\d+): (\w+)", out.stdout, re.M)
        self.assertTrue(outcomes, out.stdout)
        self.assertEqual({p for p, _, _ in outcomes}, {"0"})
        rows = (results / "segments.csv").read_text().splitlines()
        self.assertEqual(len(outcomes), len(rows) - 1, out.stdout)


if __name__ == "__main__":
    unittest.main()
