"""The loader fuzz in its long form: 10,000 examples of each of tests/test_fuzz_loaders.py's tests.

The same tests as in CI (where each runs 200 examples), with ``COILBOT_FUZZ_EXAMPLES`` raised:
the MDP JSON reader (documents and bytes), the MDP NPZ reader, the checkpoint loader and the
train-state loader.  Any input must give a valid result or BadInput.  Prints the examples run,
the outcome and the time per test.  Not a timing benchmark; it is here because it is too long
for the test suite (about 10 to 20 minutes on a shared 2-core CPU).

    python benchmarks/fuzz_loaders.py [--examples N] [-k EXPR]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TESTS = ["test_mdp_json_documents", "test_mdp_json_bytes", "test_mdp_npz_files", "test_checkpoint_loader",
         "test_train_state_loader"]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--examples", type=int, default=10_000, help="Examples per test (default 10,000).")
    ap.add_argument("-k", default=None, help="Only the tests whose name contains this.")
    args = ap.parse_args()
    env = {**os.environ, "COILBOT_FUZZ_EXAMPLES": str(args.examples),
           "PYTHONPATH": os.pathsep.join([str(ROOT / "src"), os.environ.get("PYTHONPATH", "")])}
    failed = 0
    print(f"{'test':<28} {'examples':>9} {'result':>7} {'seconds':>8}")
    for name in TESTS:
        if args.k and args.k not in name:
            continue
        t0 = time.perf_counter()
        proc = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                               f"{ROOT / 'tests' / 'test_fuzz_loaders.py'}::{name}"], env=env, cwd=ROOT,
                              capture_output=True, text=True)
        ok = proc.returncode == 0
        failed += not ok
        print(f"{name:<28} {args.examples:>9,} {'pass' if ok else 'FAIL':>7} {time.perf_counter() - t0:>8.1f}")
        if not ok:
            print(proc.stdout[-4000:])
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
