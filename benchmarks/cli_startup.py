"""Whole-process time of ``coilbot solve`` on a small MDP file, next to ``python -c pass`` and pymdptoolbox.

A CLI call on a small file is all start-up: the interpreter, the imports,
reading the file, a few hundred cheap sweeps.  Each command below is run as
a fresh process ``--runs`` times, interleaved so a change in machine load
hits all of them alike, and the median wall time (and the median CPU time,
user + system, which a busy machine inflates less) is printed with the
ratio to coilbot's:

* ``python -c pass``: the interpreter alone, the floor;
* ``coilbot solve FILE --epsilon 0.01 --json``: the console-script entry point,
  and the same without ``--epsilon`` (the default ``--tol 1e-10``, more sweeps);
* pymdptoolbox: a script that reads the same JSON file, builds MDPtoolbox's
  dense ``P`` (A×S×S) and ``R`` (S×A), runs ``ValueIteration`` with the
  same ε and prints ``V`` as JSON: the same job done with the peer;
* with ``--baseline SRC``, ``coilbot solve FILE --json`` with ``SRC`` (another
  checkout's ``src/``) first on ``PYTHONPATH``, e.g. the code before a change
  (which may not know ``--epsilon``).

The file is the paper's stochastic waypoint MDP of a 4×4 board (41 states,
5 actions), written by ``coilbot mdp waypoint``.

Run: ``.venv/bin/python benchmarks/cli_startup.py [--runs 10] [--baseline ../main/src]``
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

EPSILON = "0.01"

# The pymdptoolbox equivalent of `coilbot solve FILE --epsilon 0.01 --json`.
TOOLBOX = r"""
import json, sys, warnings
import numpy as np
import mdptoolbox.mdp
doc = json.load(open(sys.argv[1]))
S, A = len(doc["states"]), len(doc["actions"])
si = {str(s): k for k, s in enumerate(doc["states"])}
ai = {str(a): k for k, a in enumerate(doc["actions"])}
P, R = np.zeros((A, S, S)), np.zeros((S, A))
for s, a, t, p, r in doc["transitions"]:
    P[ai[str(a)], si[str(s)], si[str(t)]] += p
    R[si[str(s)], ai[str(a)]] += p * r
for t in doc.get("terminal", []):  # absorbing, value 0, as coilbot treats terminal states
    P[:, si[str(t)], :] = 0.0
    P[:, si[str(t)], si[str(t)]] = 1.0
    R[si[str(t)], :] = 0.0
with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    vi = mdptoolbox.mdp.ValueIteration(P, R, doc["gamma"], epsilon=float(sys.argv[2]))
    vi.run()
print(json.dumps({"V": dict(zip(map(str, doc["states"]), map(float, vi.V))), "iterations": vi.iter}))
"""


def _coilbot_command() -> list[str]:
    script = Path(sys.executable).with_name("coilbot")
    return [str(script)] if script.exists() else [sys.executable, "-m", "coilbot.cli"]


def _time_once(cmd: list[str], env: dict) -> tuple[float, float, str]:
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed:\n{proc.stderr}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu, proc.stdout


def _small_file(folder: Path) -> Path:
    path = folder / "waypoint4.json"
    subprocess.run([*_coilbot_command(), "mdp", "waypoint", "--board", "4", "--case", "stochastic",
                    "--out", str(path)], check=True, capture_output=True)
    return path


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=10)
    ap.add_argument("--baseline", type=Path, help="another checkout's src/ to time the same command with")
    args = ap.parse_args()

    folder = Path(tempfile.mkdtemp(prefix="coilbot-startup-"))
    try:
        path = _small_file(folder)
        solve = [*_coilbot_command(), "solve", str(path), "--json"]
        env = dict(os.environ)
        rows: dict[str, tuple[list[str], dict]] = {
            "python -c pass": ([sys.executable, "-c", "pass"], env),
            "coilbot solve": ([*solve, "--epsilon", EPSILON], env),
            "coilbot solve (--tol 1e-10)": (solve, env),
        }
        if args.baseline is not None:
            base = {**env, "PYTHONPATH": os.pathsep.join([str(args.baseline.resolve()), env.get("PYTHONPATH", "")])}
            rows[f"coilbot solve (--tol 1e-10, {args.baseline})"] = (solve, base)
        try:
            import mdptoolbox  # noqa: F401

            rows["pymdptoolbox ValueIteration"] = ([sys.executable, "-c", TOOLBOX, str(path), EPSILON], env)
        except ImportError:
            print("pymdptoolbox not installed (extra 'peers'): its row is left out")

        for cmd, e in rows.values():  # warm the OS file cache and numba's cache, if anything loads it
            _time_once(cmd, e)
        walls = {k: [] for k in rows}
        cpus = {k: [] for k in rows}
        outputs = {}
        for _ in range(args.runs):
            for name, (cmd, e) in rows.items():
                wall, cpu, out = _time_once(cmd, e)
                walls[name].append(wall)
                cpus[name].append(cpu)
                outputs[name] = out
    finally:
        shutil.rmtree(folder, ignore_errors=True)

    ours = json.loads(outputs["coilbot solve"])
    if "pymdptoolbox ValueIteration" in outputs:
        peer = json.loads(outputs["pymdptoolbox ValueIteration"])
        gap = max(abs(ours["V"][s] - v) for s, v in peer["V"].items())
        print(f"same answer: max |V_coilbot - V_pymdptoolbox| = {gap:.2e} "
              f"({ours['iterations']} and {peer['iterations']} sweeps)")
    ref = statistics.median(walls["coilbot solve"])
    print(f"whole-process time, median of {args.runs} runs ({path.name}: 41 states, 5 actions, ε = {EPSILON}):")
    for name in rows:
        w, c = statistics.median(walls[name]), statistics.median(cpus[name])
        print(f"  {name:50s} wall {w:6.3f} s   cpu {c:6.3f} s   wall / coilbot solve {w / ref:5.2f}")


if __name__ == "__main__":
    main()
