"""scripts/accuracy_figure on accuracy.json files of known content: a run where one orientation was unreachable and
one skipped by the operator still renders the rest (the PNG is written, the unprobed ones are named with their
reason); a missing or truncated accuracy.json fails with a message."""
import json
import pathlib
import subprocess
import tempfile
import unittest

ROOT = pathlib.Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "scripts" / "accuracy_figure"


def trial(mm, deg):
    return {"ok": True, "position_error_mm": mm, "angle_error_deg": deg, "true_face_normal": [0, 0, 1]}


RUN = {
    "orientations": [
        {"axis": "x", "angle_deg": 0, "repeats": 3, "position_error_mm": {"mean": 0.2, "ci95": 0.25},
         "angle_error_deg": {"mean": 0.01, "ci95": 0.02}, "probed": 3, "scored": 3, "error": None,
         "trials": [trial(0.1, 0.0), trial(0.2, 0.01), trial(0.3, 0.02)]},
        {"axis": "x", "angle_deg": 60, "repeats": 1, "position_error_mm": {"mean": None, "ci95": None},
         "angle_error_deg": {"mean": None, "ci95": None}, "probed": 0, "scored": 0,
         "error": "unreachable: no collision-free probing pose",
         "trials": [{"ok": False, "position_error_mm": None, "angle_error_deg": None,
                     "error": "unreachable: no collision-free probing pose"}]},
        {"axis": "y", "angle_deg": 30, "repeats": 0, "position_error_mm": {"mean": None, "ci95": None},
         "angle_error_deg": {"mean": None, "ci95": None}, "probed": 0, "scored": 0,
         "error": "skipped by the operator", "trials": []},
        {"axis": "y", "angle_deg": -30, "repeats": 1, "position_error_mm": {"mean": 0.25, "ci95": None},
         "angle_error_deg": {"mean": 0.004, "ci95": None}, "probed": 1, "scored": 1, "error": None,
         "trials": [trial(0.25, 0.004)]},
    ],
    "overall": {"position_error_mm": {"mean": 0.21, "ci95": 0.1}, "angle_error_deg": {"mean": 0.01, "ci95": 0.01}},
    "paper": {"position_error_mm": {"mean": 1.5, "ci95": 0.2}, "angle_error_deg": {"mean": 0.84, "ci95": 0.18}},
    "transport": "ros",
}


def run(folder):
    return subprocess.run([str(SCRIPT), str(folder)], capture_output=True, text=True, timeout=120)


class AccuracyFigure(unittest.TestCase):
    def test_unprobed_orientations_are_named_and_the_rest_renders(self):
        with tempfile.TemporaryDirectory() as d:
            folder = pathlib.Path(d)
            (folder / "accuracy.json").write_text(json.dumps(RUN))
            r = run(folder)
            self.assertEqual(r.returncode, 0, r.stderr)
            self.assertIn("accuracy_figure: x+60: not probed: unreachable: no collision-free probing pose", r.stdout)
            self.assertIn("accuracy_figure: y+30: not probed: skipped by the operator", r.stdout)
            self.assertNotIn("x0: not probed", r.stdout)
            self.assertNotIn("y-30: not probed", r.stdout)
            png = (folder / "accuracy_fig13.png").read_bytes()
            self.assertEqual(png[:8], b"\x89PNG\r\n\x1a\n")
            self.assertGreater(len(png), 10000)

    def test_missing_or_truncated_json_fails_with_a_message(self):
        with tempfile.TemporaryDirectory() as d:
            folder = pathlib.Path(d)
            r = run(folder)
            self.assertEqual(r.returncode, 1)
            self.assertIn("accuracy.json", r.stderr)
            (folder / "accuracy.json").write_text(json.dumps(RUN)[:200])
            r = run(folder)
            self.assertEqual(r.returncode, 1)
            self.assertIn("accuracy.json", r.stderr)
            self.assertFalse((folder / "accuracy_fig13.png").exists())


if __name__ == "__main__":
    unittest.main()
