"""Closed-loop control: camera observation -> waypoint state -> policy -> coil patterns -> board.

* :mod:`coilbot.control.loop` — one robot (:func:`~coilbot.control.loop.run_loop`),
  the simulated plant and the virtual rig;
* :mod:`coilbot.control.joint` — several robots, phase by phase under a joint plan.
"""
