"""Gymnasium environments of the coil board, registered on import.

==========================  ==============================================
``coilbot/Waypoint-v0``     the paper's waypoint MDP (5 actions)
``coilbot/Lattice-v0``      the whole lattice (9 actions), discrete state
``coilbot/Pixels-v0``       the lattice task seen as a 112×112×3 image
``coilbot/Physics-v0``      continuous position from the physics model
==========================  ==============================================

Episodes are cut by the envs themselves (``max_steps``), so no
``TimeLimit`` wrapper is added.
"""

from __future__ import annotations

import gymnasium as gym

ENV_IDS: dict[str, str] = {
    "coilbot/Waypoint-v0": "coilbot.envs.waypoint:WaypointEnv",
    "coilbot/Lattice-v0": "coilbot.envs.lattice:LatticeEnv",
    "coilbot/Pixels-v0": "coilbot.envs.pixels:PixelsEnv",
    "coilbot/Physics-v0": "coilbot.envs.physics:PhysicsEnv",
}

for _id, _entry in ENV_IDS.items():
    if _id not in gym.registry:
        gym.register(id=_id, entry_point=_entry, disable_env_checker=True)
