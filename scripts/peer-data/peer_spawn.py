"""Runs commands for check.py and measures each one's own peak resident memory.

Linux counts into a child's peak resident size (`ru_maxrss`) the peak of the memory it was
exec'd from: a command started straight from check.py (numpy, VTK and the references'
volumes loaded: 100 MiB and more) would show check.py's size, not its own. So check.py starts
this small process once (a fresh interpreter, standard library only, about 10 MiB) and each
command is spawned from here: its `ru_maxrss`, taken from `os.wait4` on its pid (its own, not
the RUSAGE_CHILDREN sum), is then its own peak, or this process's size where that is larger
(an upper bound: nothing under about 10 MiB is told apart, far below any bound checked).

Protocol, one JSON line each way: {"argv": [...], "stdout": PATH, "stderr": PATH,
"timeout": SECONDS} -> {"code": exit code (-9: killed at the timeout), "maxrss_kib": KiB},
or {"error": why} where it cannot be started.
"""

import json
import os
import subprocess
import sys
import threading


def run(argv, stdout, stderr, timeout):
    with open(stdout, "wb") as out, open(stderr, "wb") as err:
        try:
            child = subprocess.Popen(argv, stdin=subprocess.DEVNULL, stdout=out, stderr=err)
        except OSError as e:
            return {"error": str(e)}
    timer = threading.Timer(timeout, child.kill)
    timer.start()
    try:
        _, status, usage = os.wait4(child.pid, 0)
    finally:
        timer.cancel()
    child.returncode = os.waitstatus_to_exitcode(status)  # reaped here: Popen must not wait
    return {"code": child.returncode, "maxrss_kib": usage.ru_maxrss}


def main():
    for line in sys.stdin:
        r = json.loads(line)
        sys.stdout.write(json.dumps(run(r["argv"], r["stdout"], r["stderr"], r["timeout"])) + "\n")
        sys.stdout.flush()


if __name__ == "__main__":
    main()
