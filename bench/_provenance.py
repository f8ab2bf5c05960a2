# SPDX-License-Identifier: LGPL-2.1-or-later
"""What every benchmark prints beside its tables: the commit measured and the machine.

    commit 1a2b3c4-dirty, processor Intel(R) Xeon(R) ... (2 CPUs), load average 1.20, 2026-12-17

The commit is ``git describe --always --dirty`` of the repository (``-dirty``: measured
with uncommitted changes); the processor is ``lscpu``'s model name.  Timings compare only
within one run on one machine.
"""
import datetime
import os
import subprocess

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def commit():
    try:
        out = subprocess.run(["git", "describe", "--always", "--dirty"], cwd=ROOT,
                             capture_output=True, text=True, timeout=30)
        return out.stdout.strip() or "unknown (git describe: %s)" % out.stderr.strip()
    except (OSError, subprocess.SubprocessError) as exc:
        return "unknown (%s)" % exc


def processor():
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True, timeout=30).stdout
        for line in out.splitlines():
            if line.startswith("Model name:"):
                return line.split(":", 1)[1].strip()
    except (OSError, subprocess.SubprocessError):
        pass
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return "unknown"


def header():
    """One line: commit, processor, CPU count, load average, date."""
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    return "commit %s, processor %s (%d CPUs), load average %.2f, %s" % (
        commit(), processor(), os.cpu_count() or 0, load, datetime.date.today().isoformat())


def table(title):
    """The line to print above a table: its title and the header."""
    return "%s -- %s" % (title, header())
