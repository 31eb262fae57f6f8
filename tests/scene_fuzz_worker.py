"""A long-lived ``follower run`` for the scene fuzzing (tests/test_scene_fuzz.py).

Reads one JSON request per line on stdin, ``{"scene": PATH, "record": DIR, "stderr": FILE,
"duration": S}``, runs ``follower run PATH --duration S --record DIR --quiet`` in this
process (so pydrake is imported once) with file descriptors 1 and 2 sent to ``/dev/null``
and ``FILE``, and answers one JSON line: ``{"code": exit code or null, "traceback": bool,
"verdict_s", "verdict_cpu_s": wall and CPU time to load and check the scene, "total_s":
the whole command}``. If Drake aborts
the process, the test sees the end of the stream: that is the verdict "abort".
"""

import json
import os
import sys
import time
import traceback


def main() -> int:
    import diagrams.run_command as run_command
    from diagrams.cli import main as cli

    real_load = run_command.load_scene
    timing: dict[str, float] = {}

    def timed_load(path):
        start, cpu = time.perf_counter(), time.process_time()
        try:
            return real_load(path)
        finally:
            timing["verdict_s"] = time.perf_counter() - start
            timing["verdict_cpu_s"] = time.process_time() - cpu

    run_command.load_scene = timed_load
    replies = os.fdopen(os.dup(1), "w")
    for line in sys.stdin:
        request = json.loads(line)
        timing.clear()
        saved = os.dup(1), os.dup(2)
        with open(request["stderr"], "wb") as err, open(os.devnull, "wb") as out:
            os.dup2(out.fileno(), 1)
            os.dup2(err.fileno(), 2)
            start = time.perf_counter()
            code, crashed = None, False
            try:
                code = cli(["run", request["scene"], "--duration", str(request["duration"]),
                            "--record", request["record"], "--quiet"])
            except SystemExit as exit_:
                code = exit_.code
            except BaseException:  # a traceback: what the fuzzing looks for
                crashed = True
                traceback.print_exc()
            finally:
                sys.stdout.flush()
                sys.stderr.flush()
                os.dup2(saved[0], 1)
                os.dup2(saved[1], 2)
                for fd in saved:
                    os.close(fd)
        replies.write(json.dumps({"code": code, "traceback": crashed,
                                  "verdict_s": timing.get("verdict_s"),
                                  "verdict_cpu_s": timing.get("verdict_cpu_s"),
                                  "total_s": time.perf_counter() - start}) + "\n")
        replies.flush()
    return 0


if __name__ == "__main__":
    sys.exit(main())
