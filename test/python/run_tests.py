#!/usr/bin/python3
"""Runs the Python unit tests (test/python/test_*.py) and writes one JUnit XML report per module, so that
scripts/test counts them in its 'N passed, M failed' line.

Usage: run_tests.py RESULTS_DIR [REGEX]   (REGEX selects modules by name, as scripts/test --filter)
Prints one line per module; exit status 1 when a test failed.
"""
import pathlib
import re
import sys
import time
import unittest
import xml.etree.ElementTree as ET

HERE = pathlib.Path(__file__).resolve().parent


class RecordingResult(unittest.TestResult):
    def __init__(self):
        super().__init__()
        self.cases = []  # (classname, name, seconds, kind or None, message)
        self._started = 0.0

    def startTest(self, test):
        super().startTest(test)
        self._started = time.monotonic()

    def _record(self, test, kind=None, message=""):
        cls = type(test)
        name = getattr(test, "_testMethodName", str(test))
        self.cases.append((f"{cls.__module__}.{cls.__name__}", name, time.monotonic() - self._started, kind, message))

    def addSuccess(self, test):
        super().addSuccess(test)
        self._record(test)

    def addFailure(self, test, err):
        super().addFailure(test, err)
        self._record(test, "failure", self._exc_info_to_string(err, test))

    def addError(self, test, err):
        super().addError(test, err)
        self._record(test, "error", self._exc_info_to_string(err, test))

    def addSkip(self, test, reason):
        super().addSkip(test, reason)
        self._record(test, "skipped", reason)


def main():
    results = pathlib.Path(sys.argv[1])
    pattern = sys.argv[2] if len(sys.argv) > 2 else ""
    results.mkdir(parents=True, exist_ok=True)
    sys.path.insert(0, str(HERE))
    failed = False
    for path in sorted(HERE.glob("test_*.py")):
        name = path.stem
        if pattern and not re.search(pattern, name) and not re.search(pattern, "python_" + name):
            continue
        started = time.monotonic()
        result = RecordingResult()
        try:
            suite = unittest.defaultTestLoader.loadTestsFromName(name)
            suite.run(result)
        except Exception as e:  # an import error is a failed test, not a crash of the runner
            result.cases.append((name, "import", 0.0, "error", repr(e)))
        suite_xml = ET.Element("testsuite", name=f"python.{name}", tests=str(len(result.cases)),
                               failures=str(sum(c[3] == "failure" for c in result.cases)),
                               errors=str(sum(c[3] == "error" for c in result.cases)))
        for classname, case, seconds, kind, message in result.cases:
            el = ET.SubElement(suite_xml, "testcase", classname=classname, name=case, time=f"{seconds:.3f}")
            if kind:
                ET.SubElement(el, kind, message=message.splitlines()[-1] if message else "").text = message
        ET.ElementTree(suite_xml).write(results / f"{name}.xml", encoding="unicode")
        bad = [c for c in result.cases if c[3] in ("failure", "error")]
        failed |= bool(bad)
        print(f"   {'FAIL' if bad else 'ok  '} {name:<36} {int(time.monotonic() - started):3d}s  "
              f"{len(result.cases) - len(bad)} of {len(result.cases)} passed")
        for classname, case, _, kind, message in bad:
            print(f"        {kind}: {classname}.{case}")
            for line in message.splitlines()[-12:]:
                print(f"          {line}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
