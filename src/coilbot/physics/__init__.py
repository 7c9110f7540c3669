"""Physics of the coil array: coil fields, forces on the magnet, overdamped motion.

* :mod:`coilbot.physics.fields` — pure kernels (SI units): one coil's field per
  ampere (magpylib), force and torque on the disc magnet, far-field dipole.
* :mod:`coilbot.physics.robot` — the disc magnet and its presets.
* :mod:`coilbot.physics.table` — the tabulated force/torque of one coil per
  ampere, cached on disk, and board-wide superposition.
* :mod:`coilbot.physics.simulator` — overdamped motion of many robots with
  noise, driven by phases of coil currents.
* :mod:`coilbot.physics.pairs` — the force between two disc magnets side by
  side, tabulated with magpylib, with the dipole tail.
* :mod:`coilbot.physics.multi` — several robots together on one board:
  coil forces by polarity, magnet-magnet forces, hard-disc contacts.

The physics-estimated waypoint MDP lives above this layer:
:mod:`coilbot.actuation.estimate` (outcome statistics) and
:mod:`coilbot.mdp.physics` (the MDP).
"""
