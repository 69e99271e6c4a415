"""scripts/run_job's terminal without ROS: numbering (the files' ids), the outcome line, the heartbeat's text, and
the time left over the probing stage against two recorded jobs (test/data/run_job_timeline_mockup*.json: the
feedback of by-hand runs of the mock-up through the node suite, time_scale 8, and when the result came)."""
import importlib.machinery
import json
import pathlib
import unittest

ROOT = pathlib.Path(__file__).resolve().parents[2]
run_job = importlib.machinery.SourceFileLoader("run_job", str(ROOT / "scripts/run_job")).load_module()
TIMELINE = json.loads((ROOT / "test/data/run_job_timeline_mockup.json").read_text())
TIMELINE_RUN1 = json.loads((ROOT / "test/data/run_job_timeline_mockup_run1.json").read_text())


def replay(timeline, history=None, scale=1.0):
    """Feeds a recorded timeline (times scaled) to Progress; returns [(t, estimate, truth)] for every probing
    feedback, the Progress and the job's end."""
    progress = run_job.Progress(history)
    end = timeline["end_s"] * scale
    out = []
    for t, stage, plant_id, segment_id, done, total in timeline["feedback"][1:]:
        t *= scale
        progress.feedback(t, stage, plant_id, segment_id, done, total)
        if stage == run_job.PROBING:
            out.append((t, progress.remaining(t), end - t))
    progress.finished(end)
    return out, progress, end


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
    def test_the_recording_is_a_whole_job(self):
        stages = {row[1] for row in TIMELINE["feedback"][1:]}
        self.assertTrue({1, 3, 4, run_job.PROBING, run_job.FINISHING} <= stages)
        self.assertTrue(TIMELINE["ok"])

    def test_with_an_earlier_job_the_estimate_is_within_30_percent_over_probing(self):
        # The earlier job: the same recording's stage times. This job runs 1.4 times slower throughout (a busier
        # machine, a lower time scale): the estimate scales by the speed its first stages show.
        _, earlier, _ = replay(TIMELINE)
        history = earlier.record(earlier.total)
        rows, _, _ = replay(TIMELINE, history, scale=1.4)
        self.assertGreater(len(rows), 10)
        for t, estimate, truth in rows:
            self.assertIsNotNone(estimate, t)
            self.assertLess(abs(estimate - truth), 0.3 * truth + 3.0, "at %.1f s: ~%.0f s left, really %.0f s" %
                            (t, estimate, truth))

    def test_each_run_estimated_with_the_other_as_the_earlier_job(self):
        # Out of sample: two runs on one loaded machine (run 1 probed for 214 s, run 2 for 146 s while its first
        # stages ran only 18 % faster). Measured: within 42 % over the whole probing stage (not the 30 % aimed at).
        for this, other in ((TIMELINE, TIMELINE_RUN1), (TIMELINE_RUN1, TIMELINE)):
            _, earlier, _ = replay(other)
            rows, _, _ = replay(this, earlier.record(earlier.total))
            errors = [abs(e - truth) / truth for t, e, truth in rows if e is not None and truth > 0]
            self.assertGreater(len(errors), 40)
            self.assertLess(max(errors), 0.45, errors)

    def test_without_an_earlier_job(self):
        # The factors were fitted to run 1 (within 30 %); run 2 is out of sample (measured within 55 %).
        for timeline, bound in ((TIMELINE_RUN1, 0.31), (TIMELINE, 0.6)):
            rows, _, _ = replay(timeline)
            errors = [abs(e - truth) / truth for t, e, truth in rows if e is not None and truth > 0]
            self.assertGreater(len(errors), 40)
            self.assertLess(max(errors), bound, errors)

    def test_history_round_trip_keeps_the_last_jobs(self):
        import tempfile
        with tempfile.TemporaryDirectory() as tmp:
            path = pathlib.Path(tmp) / "times.json"
            self.assertIsNone(run_job.load_history(str(path)))
            for k in range(7):
                run_job.save_history(str(path), {"segments": k + 1, "stages": {"probing": 10.0 * (k + 1)}})
            self.assertEqual(len(json.loads(path.read_text())["jobs"]), 5)
            self.assertEqual(run_job.load_history(str(path))["segments"], 7)



if __name__ == "__main__":
    unittest.main()
