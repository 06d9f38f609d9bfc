"""Runs commands through peer_spawn.py, a small process of its own (so that the caller's numpy,
zarr or VTK are not counted in), which reports each command's own peak resident memory
(wait4 ru_maxrss). Shared by scripts/peer-data/check.py and scripts/zarr-interop."""

import json
import pathlib
import subprocess
import sys


class Spawner:
    """One peer_spawn.py process; `what` names the check in its errors, `timeout` (seconds) is
    how long a command may run before it is killed (exit code -9)."""

    def __init__(self, what, timeout):
        self.what, self.timeout = what, timeout
        spawn = pathlib.Path(__file__).resolve().parent / "peer_spawn.py"
        self.process = subprocess.Popen(
            [sys.executable, "-I", "-S", "-B", str(spawn)],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
        )

    def run(self, command, work):
        """(exit code, stdout, stderr, peak resident KiB) of `command`."""
        out, err = work / "stdout", work / "stderr"
        request = {"argv": command, "stdout": str(out), "stderr": str(err),
                   "timeout": self.timeout}
        self.process.stdin.write(json.dumps(request) + "\n")
        self.process.stdin.flush()
        answer = json.loads(self.process.stdout.readline())
        if "error" in answer:
            raise SystemExit(f"{self.what}: cannot run {command[0]}: {answer['error']}")
        decode = lambda f: f.read_bytes().decode("utf-8", "replace")
        return answer["code"], decode(out), decode(err), answer["maxrss_kib"]

    def close(self):
        self.process.stdin.close()
        self.process.wait()
