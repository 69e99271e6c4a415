"""rviz under Xvfb with software GL (LIBGL_ALWAYS_SOFTWARE): the shipped configs load, every saved view is switched
to as a double-click on the Views panel does it (clicked, activated, clicked in one burst: what crashed Debian's rviz
1.14.19, see scripts/leaf_probe_rviz) and rviz exits cleanly; no rospack error at start (config/rviz/packages)."""
import os
import pathlib
import shutil
import signal
import subprocess
import tempfile
import time
import unittest

ROOT = pathlib.Path(__file__).resolve().parents[2]
MASTER_PORT = 23611
CONFIGS = sorted((ROOT / "config/rviz").glob("*.rviz"))

DRIVER = r'''
import importlib.machinery, sys
from python_qt_binding.QtCore import QTimer
from python_qt_binding.QtWidgets import QApplication
rviz_script = importlib.machinery.SourceFileLoader("leaf_probe_rviz", sys.argv[1]).load_module()
app = QApplication(sys.argv[:1])
fix = sys.argv[3] == "fixed"
if fix:
    frame = rviz_script.make_frame(sys.argv[2])
else:  # rviz as shipped, for showing the crash
    from rviz import bindings as rviz
    frame = rviz.VisualizationFrame(); frame.setSplashPath(""); frame.initialize(sys.argv[2])
frame.show()
manager = frame.getManager().getViewManager()
tree = rviz_script.views_tree(frame)
n = manager.getNumViews()
print("loaded: %d saved views" % n, flush=True)
step = [0]
def double_click():
    k = step[0]
    if k >= n:
        print("switched every view", flush=True)
        QTimer.singleShot(500, app.quit)
        return
    name = manager.getViewAt(k).getName()
    index = tree.model().index(k + 1, 0)
    for signal in (tree.clicked, tree.activated, tree.clicked):
        signal.emit(index)
    step[0] += 1
    def check():
        current = manager.getCurrent()
        print("view %s: current %s" % (name, current.getClassId() if current else None), flush=True)
        QTimer.singleShot(200, double_click)
    QTimer.singleShot(300, check)
QTimer.singleShot(1000, double_click)
app.exec_()
print("exit clean", flush=True)
'''


def have(*tools):
    return all(shutil.which(t) for t in tools)


@unittest.skipUnless(have("xvfb-run", "roscore"), "xvfb-run or roscore missing (scripts/setup installs them)")
class RvizSmokeTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.home = pathlib.Path(tempfile.mkdtemp(prefix="leaf_probe_rviz_"))
        cls.env = {"HOME": str(cls.home), "PATH": "/usr/bin:/bin", "LIBGL_ALWAYS_SOFTWARE": "1",
                   "ROS_MASTER_URI": "http://127.0.0.1:%d" % MASTER_PORT, "ROS_HOME": str(cls.home / "ros"),
                   "ROS_PACKAGE_PATH": "%s:%s:/usr/share" % (ROOT / "config/rviz/packages", ROOT),
                   "XDG_RUNTIME_DIR": str(cls.home)}
        cls.core = subprocess.Popen(["roscore", "-p", str(MASTER_PORT)], env=cls.env, stdout=subprocess.DEVNULL,
                                    stderr=subprocess.DEVNULL, start_new_session=True)
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            if subprocess.run(["rosnode", "list"], env=cls.env, capture_output=True).returncode == 0:
                break
            time.sleep(0.5)
        (cls.home / "driver.py").write_text(DRIVER)

    @classmethod
    def tearDownClass(cls):
        os.killpg(cls.core.pid, signal.SIGINT)
        try:
            cls.core.wait(20)
        except subprocess.TimeoutExpired:
            os.killpg(cls.core.pid, signal.SIGKILL)
        shutil.rmtree(cls.home, ignore_errors=True)

    def drive(self, config, mode):
        return subprocess.run(["xvfb-run", "-a", "-s", "-screen 0 1280x1024x24", "/usr/bin/python3",
                               str(self.home / "driver.py"), str(ROOT / "scripts/leaf_probe_rviz"), str(config), mode],
                              env=self.env, capture_output=True, text=True, timeout=600)

    def test_every_config_loads_and_every_saved_view_switches(self):
        self.assertTrue(CONFIGS)
        for config in CONFIGS:
            with self.subTest(config=config.name):
                out = self.drive(config, "fixed")
                text = out.stdout + out.stderr
                self.assertEqual(out.returncode, 0, text[-3000:])
                self.assertIn("switched every view", out.stdout)
                self.assertIn("exit clean", out.stdout)
                self.assertNotIn("[rospack] Error", text)
                self.assertNotIn("media_export", text)
                self.assertRegex(out.stdout, r"loaded: [1-9]\d* saved views")
                self.assertEqual(out.stdout.count("current rviz/Orbit"), int(
                    __import__("re").search(r"loaded: (\d+)", out.stdout).group(1)))

    def test_launch_files_start_the_fixed_rviz(self):
        for name in ("sim", "view", "view_results", "bringup"):
            with self.subTest(launch=name):
                text = (ROOT / "launch" / ("%s.launch" % name)).read_text()
                self.assertIn('type="leaf_probe_rviz"', text)
                self.assertNotIn('pkg="rviz" type="rviz"', text)


if __name__ == "__main__":
    unittest.main()
