"""Documented size limits, checked before anything is allocated or looped over.

A careless or hostile input (``--board 1000000``, a 1.5 MB NPZ that expands
to 3.7 GB, a 400-digit integer) must give one line and exit status 2, never
a MemoryError, a hang or a crashed runtime.  Every size a user controls is
checked here against one limit, before the work it sizes begins:

======================  ==========================  =======================  ==============================
limit                   default                     raise it with            checked by
======================  ==========================  =======================  ==============================
:data:`BOARD`           64 coils per side           ``COILBOT_MAX_BOARD``    ``Lattice``, ``CoilArray``, CLI ``--board``
:data:`STATE_ACTIONS`   10,000,000 (s, a) pairs     ``COILBOT_MAX_STATE_ACTIONS``  ``TabularMDP``, MDP readers
:data:`NPZ_BYTES`       1 GiB uncompressed          ``COILBOT_MAX_NPZ_BYTES``  ``files.read_npz`` (zip sizes and
                                                                             ``.npy`` headers, before ``np.load``)
:data:`JSON_BYTES`      256 MiB                     ``COILBOT_MAX_JSON_BYTES``  ``files.read_json``
:data:`JSON_INT_DIGITS` 20 digits                   (fixed)                  ``files.read_json``
:data:`TEXT_BYTES`      16 MiB (TOML, CSV)          ``COILBOT_MAX_TEXT_BYTES``  ``files.read_text``
:data:`FRAMES`          5,000 frames                ``COILBOT_MAX_FRAMES``   ``coilbot simulate``, recordings
:data:`IMAGE_SIDE`      2,048 pixels                ``COILBOT_MAX_IMAGE_SIDE``  ``BoardRenderer``
:data:`SWEEPS`          100,000 sweeps              ``COILBOT_MAX_SWEEPS``,  every iterative planner without
                                                    or ``--max-iter N``      ``max_iter``
:data:`EPISODES`        10,000,000 per seed         ``COILBOT_MAX_EPISODES``  tabular learners
:data:`SEEDS`           10,000 seeds side by side   ``COILBOT_MAX_SEEDS``    tabular learners
:data:`ROLLOUTS`        100,000 per move            ``COILBOT_MAX_ROLLOUTS``  physics-estimated MDP
:data:`THREADS`         64                          ``COILBOT_MAX_THREADS``  DQN ``threads``
:data:`REPLAY_BYTES`    16 GiB                      ``COILBOT_MAX_REPLAY_BYTES``  DQN replay buffer
:data:`NETWORK_WIDTH`   4,096 units per layer       (fixed)                  DQN ``hidden``
======================  ==========================  =======================  ==============================

Nesting depth of JSON is bounded by the parser itself (Python's recursion
limit, 1000 levels by default); :func:`coilbot.files.read_json` turns the
RecursionError into one line.  A board map is bounded by the firmware:
at most ``MAX_UNITS`` × 16 coils (:mod:`coilbot.hardware.board_map`).

An environment variable that sets a limit must hold a positive integer;
anything else is itself refused with one line.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

from coilbot import _checks
from coilbot.errors import BadInput


@dataclass(frozen=True)
class Limit:
    """One documented limit: its default, and the environment variable (if any) that raises it.

    Attributes
    ----------
    what : str
        What is counted, for messages ("coils per side").
    default : int
        The limit when the environment does not set one.
    env : str or None
        Environment variable that overrides ``default`` (read at every check, so a test or a
        user can raise it for one run).
    how : str
        How to raise it when no environment variable does (e.g. "pass --max-iter N").
    """

    what: str
    default: int
    env: str | None = None
    how: str = ""

    def value(self) -> int:
        """The limit in force: the environment variable when set, else the default."""
        raw = os.environ.get(self.env, "") if self.env else ""
        if not raw.strip():
            return self.default
        try:
            value = int(raw.strip().replace("_", ""))
        except ValueError:
            value = 0
        if value < 1:
            raise BadInput(f"environment variable {self.env} must be a positive integer, got {raw!r}")
        return value

    def fix(self) -> str:
        """How to raise the limit, as the tail of a message."""
        if self.env:
            return f"set {self.env} to raise the limit"
        return self.how

    def check(self, value: int, name: str) -> int:
        """Return ``value`` if it is within the limit; otherwise raise one-line BadInput naming ``name``."""
        limit = self.value()
        if value > limit:
            fix = self.fix()
            raise BadInput(f"{name} is {value:,}, over the limit of {limit:,} {self.what}"
                           + (f"; {fix}" if fix else ""))
        return value


#: Trials of one sweep spec (cases x grid or random draws x seeds), checked before they are listed.
TRIALS = Limit("trials", 100_000, "COILBOT_MAX_TRIALS")
#: Coils per side of a board (the paper's PCB: 11).
BOARD = Limit("coils per side", 64, "COILBOT_MAX_BOARD")
#: State-action pairs of a tabular MDP (the 11x11 lattice MDP has 529 x 9).
STATE_ACTIONS = Limit("state-action pairs", 10_000_000, "COILBOT_MAX_STATE_ACTIONS")
#: Bytes of the arrays of an NPZ file once uncompressed.
NPZ_BYTES = Limit("bytes", 1 << 30, "COILBOT_MAX_NPZ_BYTES")
#: Bytes of a JSON file.
JSON_BYTES = Limit("bytes", 256 << 20, "COILBOT_MAX_JSON_BYTES")
#: Digits of an integer in a JSON file (int64 has 19).
JSON_INT_DIGITS = Limit("digits", 20, how="write large numbers as floats")
#: Bytes of a text file (board-map TOML, CSV log).
TEXT_BYTES = Limit("bytes", 16 << 20, "COILBOT_MAX_TEXT_BYTES")
#: Frames of an animation.
FRAMES = Limit("frames", 5_000, "COILBOT_MAX_FRAMES")
#: Side of a rendered image, pixels.
IMAGE_SIDE = Limit("pixels", 2_048, "COILBOT_MAX_IMAGE_SIDE")
#: Sweeps of an iterative planner when the caller gives no ``max_iter``.
SWEEPS = Limit("sweeps", 100_000, "COILBOT_MAX_SWEEPS")
#: Episodes per seed of a tabular learner.
EPISODES = Limit("episodes", 10_000_000, "COILBOT_MAX_EPISODES")
#: Seeds of a tabular learner run side by side.
SEEDS = Limit("seeds", 10_000, "COILBOT_MAX_SEEDS")
#: Simulated rollouts per move of a physics-estimated MDP.
ROLLOUTS = Limit("rollouts", 100_000, "COILBOT_MAX_ROLLOUTS")
#: Threads of torch (OpenMP aborts the process when it cannot start them).
THREADS = Limit("threads", 64, "COILBOT_MAX_THREADS")
#: Bytes of a DQN replay buffer (observations and next observations).
REPLAY_BYTES = Limit("bytes", 16 << 30, "COILBOT_MAX_REPLAY_BYTES")
#: Units in one hidden layer of a DQN network.
NETWORK_WIDTH = Limit("units per layer", 4_096, how="use narrower hidden layers")


def board_size(n, name: str = "--board") -> int:
    """Coils per side: a positive integer within :data:`BOARD`, named ``name`` in messages."""
    return BOARD.check(_checks.positive_int(n, name), name)
