#!/usr/bin/python3
"""A planner that breaks the pickbench-planner/1 protocol in the way its argument names, for the
protocol tests: ok (one valid handle), error, garbage, hang, crash, exit, wrong_id, out_of_range,
parallel, unknown_key, long_line, hang_then_ok (hangs on the first request of each process),
crash_every_other (crashes on its even requests), silent_exit (exits before reading)."""
import json
import os
import sys
import time

mode = sys.argv[1]
if mode == "silent_exit":
    sys.exit(3)
count = 0
for line in sys.stdin:
    count += 1
    req = json.loads(line)
    handle = {"position": [0.5, 0.0, 0.4], "approach": [1.0, 0.0, 0.0], "closing": [0.0, 1.0, 0.0],
              "width": 0.05, "score": 1.0, "shape": "box"}
    reply = {"id": req["id"], "handles": [handle]}
    if mode == "error":
        reply = {"id": req["id"], "error": "no model for target " + req["target"]}
    elif mode == "garbage":
        sys.stdout.write("this is not json\n")
        sys.stdout.flush()
        continue
    elif mode == "hang" or (mode == "hang_then_ok" and count == 1 and not os.environ.get("NO_HANG")):
        time.sleep(3600)
    elif mode == "crash" or (mode == "crash_every_other" and count % 2 == 0):
        sys.stderr.write("Traceback: simulated failure on request %d\n" % req["id"])
        sys.stderr.flush()
        os.abort()
    elif mode == "exit":
        sys.stderr.write("giving up\n")
        sys.exit(1)
    elif mode == "wrong_id":
        reply["id"] = req["id"] + 7
    elif mode == "out_of_range":
        handle["width"] = 0.5
    elif mode == "parallel":
        handle["closing"] = [2.0, 0.0, 0.0]
    elif mode == "unknown_key":
        handle["grip_force"] = 20
    elif mode == "long_line":
        sys.stdout.write("x" * 5000000)
        sys.stdout.flush()
        time.sleep(3600)
    # Every request must name existing frame files.
    for key in ("rgb", "depth", "camera_info"):
        if not os.path.isfile(req[key]):
            reply = {"id": req["id"], "error": "missing file " + req[key]}
    sys.stdout.write(json.dumps(reply) + "\n")
    sys.stdout.flush()
