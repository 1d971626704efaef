#!/usr/bin/python3
"""Sum the JUnit XML results of all tiers into one closing line: 'tests: N passed, N failed, N skipped'.

Exit status 1 when a test failed or errored, or when no test ran at all.
"""
import pathlib
import sys
import xml.etree.ElementTree as ET


def count(path: pathlib.Path):
    root = ET.parse(path).getroot()
    passed = failed = skipped = 0
    for case in root.iter('testcase'):
        if case.find('failure') is not None or case.find('error') is not None:
            failed += 1
        elif case.find('skipped') is not None:
            skipped += 1
        else:
            passed += 1
    # A runner that died before writing test cases leaves only a suite-level error count.
    if passed + failed + skipped == 0:
        failed += sum(int(s.get('errors', 0)) + int(s.get('failures', 0))
                      for s in [root, *root.iter('testsuite')])
    return passed, failed, skipped


def main(directory: str) -> int:
    files = sorted(pathlib.Path(directory).glob('*.xml'))
    totals = [0, 0, 0]
    for f in files:
        p, fl, s = count(f)
        if f.name.startswith('rostest-'):
            # rostest wraps each test node in one case of its own; the node's cases are in its
            # rosunit-*.xml. Count the wrapper only when it failed (the node died or never ran).
            p, s = 0, 0
            if not fl:
                continue
        print(f'  {f.name}: {p} passed, {fl} failed, {s} skipped')
        totals = [a + b for a, b in zip(totals, (p, fl, s))]
    passed, failed, skipped = totals
    print(f'tests: {passed} passed, {failed} failed, {skipped} skipped')
    return 1 if failed or not passed else 0


if __name__ == '__main__':
    sys.exit(main(sys.argv[1] if len(sys.argv) > 1 else '.'))
