"""`study export` CSVs load as they are: a study made with `study init` and filled by hand through Python's sqlite3
(as another writer would, by the schema in docs/study.md) is exported, and every CSV is read back with pandas'
read_csv when pandas is installed, else with the csv module, and compared with what was written."""
import csv
import math
import os
import pathlib
import sqlite3
import struct
import subprocess
import tempfile
import unittest

ROOT = pathlib.Path(__file__).resolve().parents[2]
TOOL = ROOT / os.environ.get("BUILD_DIR", "build") / "bin" / "study"

try:
    import pandas
except ImportError:  # the csv module checks the same files
    pandas = None

REASON = 'said "busy", then\nnothing'  # a quote, a comma and a line break in one cell
X_NM = [500.0, 510.0, 520.0]
Y_COUNTS = [1.5, float("nan"), 3.25]  # NaN: a lost sample, exported as an empty cell


def fill(path):
    db = sqlite3.connect(path)
    db.execute("PRAGMA foreign_keys = ON")
    with db:
        db.execute("INSERT INTO plants (id, label, species, pot_x_m, pot_y_m, pot_z_m) "
                   "VALUES (1, 'pot, north', 'basil', 0.5, 0.1, 0.0)")
        db.execute("INSERT INTO jobs (id, job_id, config_hash, started_utc, status) "
                   "VALUES (1, 'day-1', 'abc', '2024-05-01T08:00:00Z', 'running')")
        db.execute("INSERT INTO leaves (id, plant_id, first_seen_job, last_seen_job, status) "
                   "VALUES (1, 1, 1, 1, 'active')")
        db.execute("INSERT INTO observations (job, leaf_id, plant_id, segment_id, centroid_x_m, centroid_y_m, "
                   "centroid_z_m, normal_x, normal_y, normal_z, area_m2, point_indices) VALUES (1, 1, 1, 4, 0.1, 0.2, "
                   "0.3, 0, 0, 1, 0.00125, ?)", (struct.pack("<2i", 0, 2),))
        db.execute("INSERT INTO plant_scans (job, plant_id, point_count, points) VALUES (1, 1, 3, ?)",
                   (struct.pack("<9f", *range(9)),))
        db.execute("INSERT INTO attempts (id, job, plant_id, leaf_id, segment_id, candidate_id, outcome, reason, "
                   "time_utc) VALUES (1, 1, 1, 1, 4, 0, 'instrument_failed', ?, '2024-05-01T08:10:00Z')", (REASON,))
        blob = lambda values: struct.pack(f"<{len(values)}d", *values)  # noqa: E731
        db.execute("INSERT INTO measurements (id, attempt_id, instrument, x_unit, y_unit, point_count, x_values, "
                   "y_values, time_utc) VALUES (1, 1, 'raman_sim', 'nm', 'counts', 3, ?, ?, '2024-05-01T08:10:01Z')",
                   (blob(X_NM), blob(Y_COUNTS)))
        db.execute("INSERT INTO measurement_scalars VALUES (1, 'fv_fm', 0.81), (1, 'spad', NULL)")
    db.close()


def read(path):
    """Rows as dicts of text ('' for an empty cell), through pandas when it is there."""
    if pandas is not None:
        frame = pandas.read_csv(path)
        return [{k: ("" if isinstance(v, float) and math.isnan(v) else str(v)) for k, v in row.items()}
                for row in frame.to_dict("records")], frame
    with open(path, newline="") as f:
        return list(csv.DictReader(f)), None


@unittest.skipUnless(TOOL.exists(), f"{TOOL} is not built")
class StudyExport(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.dir = pathlib.Path(self.tmp.name)
        self.study = self.dir / "study.db"
        run = subprocess.run([str(TOOL), "init", str(self.study), "--chamber", "room-3"], capture_output=True,
                             text=True)
        self.assertEqual(run.returncode, 0, run.stderr)
        fill(self.study)
        run = subprocess.run([str(TOOL), "export", str(self.study), "--csv", str(self.dir / "csv")],
                             capture_output=True, text=True)
        self.assertEqual(run.returncode, 0, run.stderr)

    def tearDown(self):
        self.tmp.cleanup()

    def test_every_file_loads_with_its_header(self):
        for name in ["plants", "leaves", "jobs", "observations", "plant_scans", "attempts", "measurements", "scalars",
                     "spectra"]:
            rows, _ = read(self.dir / "csv" / f"{name}.csv")
            self.assertEqual(len(rows), {"jobs": 1, "scalars": 2, "spectra": 3}.get(name, 1), name)

    def test_values_come_back(self):
        plants, _ = read(self.dir / "csv" / "plants.csv")
        self.assertEqual(plants[0]["plant_label"], "pot, north")
        attempts, _ = read(self.dir / "csv" / "attempts.csv")
        self.assertEqual(attempts[0]["reason"], REASON)
        self.assertEqual(attempts[0]["position_error_m"], "")
        observations, frame = read(self.dir / "csv" / "observations.csv")
        self.assertAlmostEqual(float(observations[0]["area_m2"]), 0.00125, places=15)
        self.assertEqual(observations[0]["job_started_utc"], "2024-05-01T08:00:00Z")
        self.assertEqual(observations[0]["leaf_point_count"], "2")
        scans, _ = read(self.dir / "csv" / "plant_scans.csv")
        self.assertEqual(scans[0]["point_count"], "3")
        if frame is not None:  # numbers are numbers, and the times parse as UTC
            self.assertEqual(str(frame["area_m2"].dtype), "float64")
            self.assertEqual(str(pandas.to_datetime(frame["job_started_utc"]).dt.tz), "UTC")
        scalars, _ = read(self.dir / "csv" / "scalars.csv")
        self.assertEqual({r["name"]: r["value"] for r in scalars}, {"fv_fm": "0.81", "spad": ""})
        spectra, _ = read(self.dir / "csv" / "spectra.csv")
        self.assertEqual([float(r["x"]) for r in spectra], X_NM)
        self.assertEqual([r["y"] for r in spectra], ["1.5", "", "3.25"])
        self.assertEqual({r["y_unit"] for r in spectra}, {"counts"})


if __name__ == "__main__":
    unittest.main()
