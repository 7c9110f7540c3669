"""Function approximation for the board: the lecture's MLP (NumPy) and DQN (PyTorch).

:mod:`coilbot.deep.mlp` and :mod:`coilbot.deep.lecture_dqn` need only NumPy;
:mod:`coilbot.deep.networks` and :mod:`coilbot.deep.dqn` import torch.
"""
