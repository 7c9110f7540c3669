"""The lab dashboard's frame rate in a real browser, and what the server process spends on it.

Starts ``coilbot lab`` (virtual board, simulated camera) as its own process,
opens the page in headless chromium, claims control and runs the robot from
the paper's start (centre of coil (11, 11)) to its goal (centre of coil
(1, 1)), 20 moves, and over a ``--seconds`` window (default 10) prints:

- the frames the page decoded and drew per second;
- the CPU of the whole server process (all threads: web server, loop thread
  with the simulated camera, tracker and JPEG encoder, virtual board), from
  ``/proc/PID/stat``, as a share of one core;
- the loop thread's share (its own ``thread_time``, which the page receives),
  split into the simulated physics, the frames (simulated camera, tracker,
  JPEG) and the rest; the web server's (uvicorn's event loop, the CLI's
  main thread); and what the other threads (virtual board, keep-alive) take.

There is no peer to race: the issue's targets are printed beside the figures
(>= 10 frames/s with the server below 30 % of one core).

    python benchmarks/lab_dashboard.py [--seconds 10] [--fps 12]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path


def cpu_seconds(pid: int, tid: int | None = None) -> float:
    """utime + stime of process ``pid`` (all its threads), or of its thread ``tid``, seconds."""
    path = f"/proc/{pid}/stat" if tid is None else f"/proc/{pid}/task/{tid}/stat"
    fields = Path(path).read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--fps", type=float, default=12.0)
    args = ap.parse_args()

    from coilbot.lab.browser import (
        browser_missing,
        claim_control,
        click_waypoint,
        launch_chromium,
        open_page,
        wait_until,
    )
    from coilbot.lab.server import bind_socket

    reason = browser_missing()
    if reason:
        print(f"lab dashboard benchmark skipped: {reason}")
        return 0
    from playwright.sync_api import sync_playwright

    sock = bind_socket("127.0.0.1", 0)
    port = sock.getsockname()[1]
    sock.close()
    token = "benchmark-token-0123456789"
    cmd = [sys.executable, "-m", "coilbot.cli", "lab", "--http-port", str(port), "--token", token,
           "--fps", str(args.fps), "--json"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        line = proc.stdout.readline()
        if not line.startswith("{"):
            print(f"coilbot lab did not start: {line}{proc.stdout.read()}")
            return 1
        url = json.loads(line)["url"]
        with sync_playwright() as pw:
            browser = launch_chromium(pw)
            page = open_page(browser, url)
            claim_control(page)
            click_waypoint(page, 13)
            wait_until(page, "window.coilbotLab.state.robots[0].goal === 13")
            page.click("#start")
            wait_until(page, "window.coilbotLab.state.mode === 'running'")
            time.sleep(1.0)
            probe = ("() => { const s = window.coilbotLab.state, t = s.timing;"
                     " return [window.coilbotLab.framesDrawn, s.seq, t.loop_cpu_s, t.physics_cpu_s, t.view_cpu_s]; }")
            f0, q0, *loop0 = page.evaluate(probe)
            # The CLI runs uvicorn in its main thread, whose thread id is the process id.
            c0, w0, t0 = cpu_seconds(proc.pid), cpu_seconds(proc.pid, proc.pid), time.monotonic()
            time.sleep(args.seconds)
            f1, q1, *loop1 = page.evaluate(probe)
            c1, w1, t1 = cpu_seconds(proc.pid), cpu_seconds(proc.pid, proc.pid), time.monotonic()
            mode = page.evaluate("() => window.coilbotLab.state.mode")
            browser.close()
    finally:
        proc.terminate()
        proc.wait(timeout=20)
    dt = t1 - t0
    fps = (f1 - f0) / dt
    total = 100 * (c1 - c0) / dt
    web = 100 * (w1 - w0) / dt
    loop, physics, view = (100 * (b - a) / dt for a, b in zip(loop0, loop1))
    print(f"lab dashboard, {args.seconds:.0f} s of a run ({mode} at the end), requested {args.fps:g} frames/s, "
          f"{os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f}")
    print(f"  page frames drawn       {fps:6.1f} /s      (target >= 10)")
    print(f"  server states published {(q1 - q0) / dt:6.1f} /s")
    print(f"  server process CPU      {total:6.1f} % of one core (target < 30)")
    print(f"    loop thread           {loop:6.1f} %, of which")
    print(f"      physics             {physics:6.1f} %  (the simulated magnet)")
    print(f"      frames              {view:6.1f} %  (simulated camera render, tracker, JPEG encode)")
    print(f"      the rest            {loop - physics - view:6.1f} %  (state documents, planning, coil frames)")
    print(f"    web server            {web:6.1f} %  (uvicorn's event loop: HTTP, WebSocket fan-out)")
    print(f"    other threads         {total - loop - web:6.1f} %  (virtual board, keep-alive, supervisor, "
          "OpenCV workers)")
    print(f"  CPU per frame           {10 * total / max(fps, 1e-9):6.1f} ms")
    return 0


if __name__ == "__main__":
    sys.exit(main())
