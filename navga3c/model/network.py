"""NavGA3C: the NavA3C network of Mirowski et al. as the paper modifies it (Fig. 1, §II-A).

    rgb ─ conv 16×8×8/4 ─ conv 32×4×4/2 ─ fc 256 ─┬──────────────────────────── D1 (fc 128 → 64 × 8)
                                                  ├─ LSTM1 (64) ◀ r_{t-1}
                                                  └─ LSTM2 (256) ◀ LSTM1, v_t, a_{t-1}, g ─┬─ π (21), V
                                                                                           ├─ D2 (fc 128 → 64 × 8)
                                                                                           └─ P  (fc 128 → 256)

``g`` is the task's goal input (PointNav: the goal's distance and bearing; the paper's task has none, and
the network is the paper's); PointNav's π has a 22nd action, stop.

Inputs are time-major: (T, B, ...). The auxiliary heads are made from their task specs
(:mod:`navga3c.model.aux_tasks`) and exist only when their β is non-zero; each is an attribute named after
its task (``net.d1``), so checkpoints name their weights ``d1.0.weight`` and so on.
"""

from __future__ import annotations

from typing import NamedTuple

import torch
from torch import nn

from navga3c.model import LSTM1_SIZE, LSTM2_SIZE
from navga3c.model.aux_tasks import AuxTask, tasks_of
from navga3c.model.presets import AuxWeights

ENCODER_SIZE, AUX_HIDDEN = 256, 128


class LSTMState(NamedTuple):
    """Hidden and cell states of both LSTMs, each (B, size)."""

    h1: torch.Tensor
    c1: torch.Tensor
    h2: torch.Tensor
    c2: torch.Tensor


class NetOutput(NamedTuple):
    """Per-step outputs, each (T, B, ...)."""

    logits: torch.Tensor  # (T, B, actions)
    value: torch.Tensor  # (T, B)
    aux: dict[str, torch.Tensor]  # task name → (T, B, cells, classes), for each head (none with with_aux=False)


def _aux_head(inputs: int, outputs: int) -> nn.Sequential:
    return nn.Sequential(nn.Linear(inputs, AUX_HIDDEN), nn.ReLU(), nn.Linear(AUX_HIDDEN, outputs))


class NavGA3CNet(nn.Module):
    def __init__(
        self,
        image_height: int = 84,
        image_width: int = 84,
        num_actions: int = 21,
        velocity_size: int = 2,
        aux: AuxWeights | None = None,
        goal_size: int = 0,
    ) -> None:
        super().__init__()
        self.num_actions = num_actions
        self.conv = nn.Sequential(
            nn.Conv2d(3, 16, kernel_size=8, stride=4), nn.ReLU(), nn.Conv2d(16, 32, kernel_size=4, stride=2), nn.ReLU()
        )
        with torch.no_grad():
            conv_size = self.conv(torch.zeros(1, 3, image_height, image_width)).numel()
        self.fc = nn.Linear(conv_size, ENCODER_SIZE)
        # Each LSTM's inputs over the whole unroll are known before it runs (LSTM2 takes LSTM1's outputs),
        # so both run as whole-sequence nn.LSTM calls rather than a Python loop over steps.
        self.lstm1 = nn.LSTM(ENCODER_SIZE + 1, LSTM1_SIZE)
        self.lstm2 = nn.LSTM(ENCODER_SIZE + LSTM1_SIZE + velocity_size + num_actions + goal_size, LSTM2_SIZE)
        self.policy = nn.Linear(LSTM2_SIZE, num_actions)
        self.value = nn.Linear(LSTM2_SIZE, 1)
        self.aux_tasks: list[AuxTask] = tasks_of(aux or {})
        sizes = {"encoder": ENCODER_SIZE, "lstm": LSTM2_SIZE}
        for task in self.aux_tasks:
            self.add_module(task.name, _aux_head(sizes[task.source], task.cells * task.classes))

    def initial_state(self, batch: int, device: torch.device | str | None = None) -> LSTMState:
        def zeros(size: int) -> torch.Tensor:
            return torch.zeros(batch, size, device=device)

        return LSTMState(zeros(LSTM1_SIZE), zeros(LSTM1_SIZE), zeros(LSTM2_SIZE), zeros(LSTM2_SIZE))

    def encode(self, rgb: torch.Tensor) -> torch.Tensor:
        """uint8 images (N, H, W, 3) → encoder features (N, 256)."""
        x = rgb.permute(0, 3, 1, 2).float().div_(255.0)
        return torch.relu(self.fc(self.conv(x).flatten(1)))

    def forward(
        self,
        rgb: torch.Tensor,
        prev_reward: torch.Tensor,
        velocity: torch.Tensor,
        prev_action: torch.Tensor,
        goal: torch.Tensor,
        state: LSTMState,
        with_aux: bool = True,
    ) -> tuple[NetOutput, LSTMState]:
        """Unroll over T steps from ``state``; returns the outputs and the state after the last step.

        ``with_aux=False`` skips the auxiliary heads (the predictors need only π and V).
        """
        steps, batch = rgb.shape[:2]
        features = self.encode(rgb.reshape(steps * batch, *rgb.shape[2:])).view(steps, batch, -1)
        h1, c1, h2, c2 = (s.unsqueeze(0) for s in state)
        low, (h1, c1) = self.lstm1(torch.cat([features, prev_reward], dim=2), (h1, c1))
        top, (h2, c2) = self.lstm2(torch.cat([features, low, velocity, prev_action, goal], dim=2), (h2, c2))
        aux = {}
        if with_aux:
            inputs = {"encoder": features, "lstm": top}
            for task in self.aux_tasks:
                head = getattr(self, task.name)
                aux[task.name] = head(inputs[task.source]).view(steps, batch, task.cells, task.classes)
        output = NetOutput(self.policy(top), self.value(top).squeeze(-1), aux)
        return output, LSTMState(h1[0], c1[0], h2[0], c2[0])
