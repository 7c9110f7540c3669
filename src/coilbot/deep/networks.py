"""Q-networks in PyTorch: the paper's convolutional network and an MLP for vector states.

Observation scaling lives inside the network, so replay buffers keep raw
observations (uint8 frames, integer states) and a checkpoint is usable on
raw env output:

* images ``(B, H, W, C)`` uint8 become ``(B, C, H, W)`` floats in [0, 1]
  (the permuted view is already channels-last in memory, the fast layout
  for CPU convolutions);
* discrete states ``(B,)`` int become one-hot vectors;
* vectors ``(B, D)`` pass through as float32.
"""

from __future__ import annotations

import torch
from torch import nn


class Scale(nn.Module):
    """Raw observation batch -> float features (see the module docstring)."""

    def __init__(self, kind: str, n: int = 0):
        super().__init__()
        self.kind = kind
        self.n = n

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Float inputs: images (B, H, W, C) uint8 to (B, C, H, W) in [0, 1], states one-hot, vectors as float."""
        if self.kind == "image":
            return x.permute(0, 3, 1, 2).float().mul_(1.0 / 255.0)
        if self.kind == "discrete":
            return nn.functional.one_hot(x.long(), self.n).float()
        return x.float()


class PaperCNN(nn.Module):
    """The paper's (and Mnih et al. 2013's) torso: 16@8×8/4, 32@4×4/2, FC 256, ReLU after each.

    Parameters
    ----------
    shape : (H, W, C)
        Observation shape (channels last, as the env emits it).
    """

    def __init__(self, shape: tuple[int, int, int]):
        super().__init__()
        H, W, C = shape
        self.conv = nn.Sequential(
            nn.Conv2d(C, 16, kernel_size=8, stride=4),
            nn.ReLU(),
            nn.Conv2d(16, 32, kernel_size=4, stride=2),
            nn.ReLU(),
            nn.Flatten(),
        )
        with torch.no_grad():
            flat = self.conv(torch.zeros(1, C, H, W)).shape[1]
        self.fc = nn.Sequential(nn.Linear(flat, 256), nn.ReLU())
        self.out_features = 256

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Features (B, F) of a batch of images (B, C, H, W)."""
        return self.fc(self.conv(x))


class MLPTorso(nn.Module):
    """Fully connected ReLU layers for vector (or one-hot) states."""

    def __init__(self, in_features: int, hidden: tuple[int, ...]):
        super().__init__()
        layers: list[nn.Module] = []
        for h in hidden:
            layers += [nn.Linear(in_features, h), nn.ReLU()]
            in_features = h
        self.body = nn.Sequential(*layers)
        self.out_features = in_features

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Features (B, F) of a batch of vectors (B, n)."""
        return self.body(x)


class QNetwork(nn.Module):
    """Scaling, a torso and a Q head (plain or dueling), one output per action.

    Parameters
    ----------
    kind : {"image", "discrete", "vector"}
        Observation kind (see :func:`observation_kind`).
    shape : tuple of int
        Observation shape; for ``"discrete"``, ``(n_states,)``.
    n_actions : int
    dueling : bool
        Dueling head (Wang et al. 2016): ``Q = V + A - mean(A)``.
    hidden : tuple of int
        Hidden layer widths of the MLP torso (vector and discrete states).
    """

    def __init__(self, kind: str, shape: tuple[int, ...], n_actions: int, *, dueling: bool = False, hidden=(64, 64)):
        super().__init__()
        self.scale = Scale(kind, shape[0] if kind == "discrete" else 0)
        if kind == "image":
            self.torso = PaperCNN(tuple(shape))
        else:
            self.torso = MLPTorso(int(shape[0]), tuple(hidden))
        f = self.torso.out_features
        self.dueling = dueling
        if dueling:
            self.value = nn.Linear(f, 1)
            self.advantage = nn.Linear(f, n_actions)
        else:
            self.head = nn.Linear(f, n_actions)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        """Action values (B, n_actions) of a batch of raw observations."""
        h = self.torso(self.scale(obs))
        if self.dueling:
            a = self.advantage(h)
            return self.value(h) + a - a.mean(dim=1, keepdim=True)
        return self.head(h)


def observation_kind(space) -> tuple[str, tuple[int, ...]]:
    """Kind and shape of a Gymnasium observation space, for :class:`QNetwork`."""
    from gymnasium import spaces

    from coilbot.errors import BadInput

    if isinstance(space, spaces.Discrete):
        return "discrete", (int(space.n),)
    if isinstance(space, spaces.Box):
        if space.dtype == "uint8" and len(space.shape) == 3:
            return "image", tuple(int(x) for x in space.shape)
        if len(space.shape) == 1:
            return "vector", (int(space.shape[0]),)
    raise BadInput(f"DQN needs a Discrete, 1-D Box or (H, W, C) uint8 image observation space, got {space}")
