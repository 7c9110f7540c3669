"""coilbot's Gymnasium ids, registered by ``import coilbot`` without importing Gymnasium.

``import coilbot`` (or ``gymnasium.register_envs(coilbot)``, which is only
there to keep linters from dropping the import) is enough for
``gymnasium.make("coilbot/Waypoint-v0")``.  Importing Gymnasium costs a
few hundred milliseconds, which every ``coilbot`` command would pay, so
the ids are registered the moment Gymnasium is imported: at once when it
already is, otherwise by a post-import hook on ``sys.meta_path`` that
removes itself after it fired.

The entry points are strings, so registering imports none of coilbot's
environments either; :mod:`coilbot.envs` also registers on import.
"""

from __future__ import annotations

import importlib.abc
import importlib.util
import sys

#: id -> keyword arguments of ``gymnasium.register``.  ``max_episode_steps`` is each
#: env's default ``max_steps``; ``gymnasium.make`` builds the env with ``max_steps=None``
#: (no limit of its own) and its ``TimeLimit`` wrapper cuts the episode, so
#: ``gymnasium.make(id, max_episode_steps=K)`` works as for any Gymnasium env.
ENV_SPECS: dict[str, dict] = {
    "coilbot/Waypoint-v0": {"entry_point": "coilbot.envs.waypoint:WaypointEnv", "max_episode_steps": 200},
    "coilbot/Lattice-v0": {"entry_point": "coilbot.envs.lattice:LatticeEnv", "max_episode_steps": 100},
    "coilbot/Pixels-v0": {"entry_point": "coilbot.envs.pixels:PixelsEnv", "max_episode_steps": 100},
    "coilbot/Physics-v0": {
        "entry_point": "coilbot.envs.physics:PhysicsEnv",
        "vector_entry_point": "coilbot.envs.physics_vector:PhysicsVectorEnv",
        "max_episode_steps": 50,
    },
}
for _spec in ENV_SPECS.values():
    _spec["kwargs"] = {"max_steps": None}


def register(gym) -> None:
    """Register every id of :data:`ENV_SPECS` with the ``gymnasium`` module ``gym`` (once)."""
    for env_id, kwargs in ENV_SPECS.items():
        if env_id not in gym.registry:
            gym.register(id=env_id, **kwargs)


class _AfterGymnasium(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    """Finds ``gymnasium`` with the other finders, runs it, then registers coilbot's ids."""

    def find_spec(self, name, path=None, target=None):
        if name != "gymnasium":
            return None
        _remove_hook()
        spec = importlib.util.find_spec(name)
        if spec is None or spec.loader is None:
            return spec
        self._loader = spec.loader
        spec.loader = self
        return spec

    def create_module(self, spec):
        return self._loader.create_module(spec)

    def exec_module(self, module) -> None:
        self._loader.exec_module(module)
        # Hand the module its own loader back (resource readers and reloads use it).
        module.__loader__ = module.__spec__.loader = self._loader
        register(module)


def _remove_hook() -> None:
    sys.meta_path[:] = [f for f in sys.meta_path if not isinstance(f, _AfterGymnasium)]


def register_on_import() -> None:
    """Register now if Gymnasium is imported, else as soon as it is."""
    gym = sys.modules.get("gymnasium")
    if gym is not None and hasattr(gym, "registry"):
        register(gym)
    elif not any(isinstance(f, _AfterGymnasium) for f in sys.meta_path):
        sys.meta_path.insert(0, _AfterGymnasium())
