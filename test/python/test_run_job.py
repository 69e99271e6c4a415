"""scripts/run_job's terminal without ROS: numbering (the files' ids), the outcome line, the heartbeat's text, and
the time left over the probing stage against recorded jobs (test/data/run_job_timeline_*.json: the feedback of by-hand
runs of the mock-up through the node suite, sim.launch time_scale 8, `scripts/run_job --timeline`, and when the result
came): one on this 2-core machine otherwise quiet (quiet_1), two back to back under a light, even load (light_1,
light_2), and two while four other engineers built and tested beside them (busy_steady: the load even; busy_rising:
each leaf visit slowing from 6 to 12 s as their builds piled up). The bounds are the measured errors of the estimate
(replays are deterministic), not the 30 % aimed at where they are above it."""
import importlib.machinery
import json
import pathlib
import unittest

ROOT = pathlib.Path(__file__).resolve().parents[2]
run_job = importlib.machinery.SourceFileLoader("run_job", str(ROOT / "scripts/run_job")).load_module()
RUNS = {name: json.loads((ROOT / ("test/data/run_job_timeline_%s.json" % name)).read_text())
        for name in ("quiet_1", "light_1", "light_2", "busy_steady", "busy_rising")}
# Within 30 % of the time left; in the last seconds, within 2 s (the finishing stage alone varies by that much).
SLACK_S = 2.0


def replay(timeline, history=None, scale=1.0, heartbeat_s=1.0):
    """Feeds a recorded timeline (times scaled) to Progress; returns [(t, estimate, truth)] at every probing feedback
    and every heartbeat_s between them (the heartbeat line shows the estimate too), the Progress and the job's end."""
    progress = run_job.Progress(history)
    end = timeline["end_s"] * scale
    feedback = timeline["feedback"][1:]
    out = []
    for k, (t, stage, plant_id, segment_id, done, total) in enumerate(feedback):
        t *= scale
        progress.feedback(t, stage, plant_id, segment_id, done, total)
        if stage == run_job.PROBING:
            following = feedback[k + 1][0] * scale if k + 1 < len(feedback) else end
            at = t
            while at < following:
                out.append((at, progress.remaining(at), end - at))
                at += heartbeat_s
    progress.finished(end)
    return out, progress, end


def errors(rows):
    """Each estimate's error beyond SLACK_S, as a share of the time really left."""
    return [max(abs(e - truth) - SLACK_S, 0.0) / truth for _, e, truth in rows if e is not None and truth > 0]


def earlier(name):
    """The history file's entry for a recorded job, as scripts/run_job keeps it."""
    _, progress, _ = replay(RUNS[name])
    return progress.record(progress.total)


class TerminalTest(unittest.TestCase):
    def test_outcome_line_keeps_the_files_numbering(self):
        line = ("segment 29/41  plant 0 seg  3  probed      candidate 68 (1 of 8 tried), plan 7.7 ms, tool 0.36 m"
                " | 83 s, ~34 s left")
        self.assertEqual(run_job.outcome_text(line, 2.5),
                         "plant 0 seg 3: probed candidate 68 (1 of 8 tried), plan 7.7 ms, tool 0.36 m (2.5 s)")
        self.assertEqual(run_job.outcome_text("segment 1/2  plant 3 seg  0  unreachable 8 of 8 tried: none | 1 s"),
                         "plant 3 seg 0: unreachable 8 of 8 tried: none")

    def test_clock_prefix_is_utc(self):
        self.assertRegex(run_job.clock_prefix(12.34), r"^\[\d\d:\d\d:\d\dZ +\+12\.3 s\]$")

    def test_heartbeat_says_what_it_waits_for(self):
        p = run_job.Progress()
        p.feedback(0.0, 1)
        self.assertEqual(p.waiting_for(), "mapping")
        p.feedback(5.0, run_job.PROBING, 2, 7, 0, 3)
        self.assertEqual(p.waiting_for(), "probing plant 2 seg 7 (0 of 3 segments done)")
        p.feedback(6.0, run_job.PROBING, 2, 8, 1, 3)
        p.feedback(7.0, run_job.PROBING, 0, 1, 1, 3)  # all three visited, two left for the second pass
        self.assertIn("planning the second pass", p.waiting_for())
        self.assertIn("2 segments", p.waiting_for())


class EtaTest(unittest.TestCase):
    def test_the_recordings_are_whole_jobs(self):
        for name, timeline in RUNS.items():
            stages = {row[1] for row in timeline["feedback"][1:]}
            self.assertTrue({1, 3, 4, run_job.PROBING, run_job.FINISHING} <= stages, name)
            self.assertTrue(timeline["ok"], name)

    def test_each_run_of_a_pair_with_the_other_as_the_earlier_job(self):
        # Measured: light_1 after light_2 within 37 %, light_2 after light_1 within 31 % (the earlier job's finishing
        # and second pass, in units of the pace, differ by 20 % between two runs under the same load).
        for this, other, bound in (("light_1", "light_2", 0.38), ("light_2", "light_1", 0.32)):
            rows, _, _ = replay(RUNS[this], earlier(other))
            e = errors(rows)
            self.assertGreater(len(e), 60)
            self.assertEqual(len(e), len(rows), "an estimate at every point of the probing stage")
            self.assertLess(max(e), bound, "%s after %s: %s" % (this, other, e))

    def test_a_slower_job_is_estimated_by_its_own_pace(self):
        # The earlier job: the same recording. This job runs 1.4 times slower throughout (a busier machine, a lower
        # time scale): the shape is the same, the pace is measured.
        rows, _, _ = replay(RUNS["quiet_1"], earlier("quiet_1"), scale=1.4)
        self.assertLess(max(errors(rows)), 0.3)

    def test_without_an_earlier_job_the_default_shape(self):
        # DEFAULT_SHAPE was measured on quiet_1 (within 14 %); the others are out of sample: light_1 within 33 %
        # (its scans disturbed), light_2 within 26 %, busy_steady within 17 %.
        for name, bound in (("quiet_1", 0.15), ("light_1", 0.34), ("light_2", 0.27), ("busy_steady", 0.18)):
            rows, _, _ = replay(RUNS[name])
            e = errors(rows)
            self.assertGreater(len(e), 60)
            self.assertLess(max(e), bound, "%s: %s" % (name, e))

    def test_a_load_that_grows_during_the_job(self):
        # The pace is measured as it goes, so a job whose leaf visits slow down 2x after the pace was measured is
        # underestimated: measured within 44 % with busy_steady as the earlier job.
        rows, _, _ = replay(RUNS["busy_rising"], earlier("busy_steady"))
        self.assertLess(max(errors(rows)), 0.45)

    def test_the_recorded_shape_is_the_jobs_own(self):
        job = earlier("quiet_1")
        self.assertEqual(set(job["shape"]), set(run_job.SHAPE_KEYS))
        for key, default in run_job.DEFAULT_SHAPE.items():
            self.assertAlmostEqual(job["shape"][key], default, delta=0.15 * default, msg=key)
        self.assertGreater(job["pace_s"], 0.5)

    def test_history_round_trip_keeps_the_last_jobs(self):
        import tempfile
        with tempfile.TemporaryDirectory() as tmp:
            path = pathlib.Path(tmp) / "times.json"
            self.assertIsNone(run_job.load_history(str(path)))
            for k in range(7):
                run_job.save_history(str(path), {"segments": k + 1, "stages": {"probing": 10.0 * (k + 1)}})
            self.assertEqual(len(json.loads(path.read_text())["jobs"]), 5)
            self.assertEqual(run_job.load_history(str(path))["segments"], 7)

    def test_the_shape_is_the_median_of_the_kept_jobs(self):
        # One job on a busier machine (its finishing took 3x as long per visit) does not set the next one's shape.
        import tempfile
        quiet = earlier("quiet_1")
        busy = json.loads(json.dumps(quiet))
        busy["shape"]["finishing_t1"] *= 3.0
        with tempfile.TemporaryDirectory() as tmp:
            path = str(pathlib.Path(tmp) / "times.json")
            for job in (quiet, quiet, busy):
                run_job.save_history(path, job)
            history = run_job.load_history(path)
            self.assertAlmostEqual(history["shape"]["finishing_t1"], quiet["shape"]["finishing_t1"])
            # A history from before shapes were kept: the default shape.
            run_job.save_history(path, {"segments": 3, "stages": {"probing": 30.0}})
            self.assertEqual(run_job.Progress({"segments": 3, "stages": {"probing": 30.0}}).shape,
                             run_job.DEFAULT_SHAPE)


if __name__ == "__main__":
    unittest.main()
