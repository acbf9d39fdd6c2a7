"""Training VRProp-Net+ on a CPU: time-budgeted, checkpointed and resumable, early-stopped on a
validation split, never leaving a NaN model behind."""
from __future__ import annotations

import copy
import math
import os
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import torch

from .augment import random_roll
from .data import Tensors
from .loss import VRPropLoss
from .model import NetConfig, VRPropNet, project_to_so3


class TrainError(RuntimeError):
    pass


@dataclass
class TrainConfig:
    minutes: float = 20.0       # wall-clock budget of this run (a resumed run adds its own)
    lr: float = 1e-3
    cosine: bool = True         # cosine decay of lr over the budget
    batch: int = 64
    c: float = 0.5              # weight of the silhouette loss
    sil_samples: int = 32       # samples per batch that get the silhouette loss (samples/docs/training.md)
    val_fraction: float = 0.05
    eval_every: int = 150       # steps
    patience: int = 8           # evaluations improving neither validation measure before stopping early
    roll: bool = True           # turn each batch's crops about their rays by random angles (augment.py)
    threads: int = 2
    seed: int = 0


@dataclass
class History:
    steps: list[int] = field(default_factory=list)
    train: list[float] = field(default_factory=list)
    val: list[float] = field(default_factory=list)
    val_rot_deg: list[float] = field(default_factory=list)
    val_w_mae: list[float] = field(default_factory=list)
    val_vertex_cm: list[float] = field(default_factory=list)  # what picks the exported model

    def best(self) -> int | None:
        """Index of the evaluation with the smallest vertex error (the exported model's)."""
        return min(range(len(self.val_vertex_cm)), key=self.val_vertex_cm.__getitem__) if self.val_vertex_cm else None

    def stale(self) -> int:
        """Evaluations since the last one that set a new low of the validation vertex RMS or of the
        validation loss. Over-fitting raises both; the vertex RMS alone (1000 samples) is noisy to
        +-0.05 cm, and stopped a box whose loss and rotation error were still falling."""
        low_vertex = low_loss = math.inf
        since = 0
        n = min(len(self.val_vertex_cm), len(self.val))  # runs from before the vertex RMS lack its start
        for vertex, loss in zip(self.val_vertex_cm[len(self.val_vertex_cm) - n:], self.val[len(self.val) - n:]):
            since = 0 if vertex < low_vertex or loss < low_loss else since + 1
            low_vertex, low_loss = min(low_vertex, vertex), min(low_loss, loss)
        return since


def rotation_error_deg(Ra: torch.Tensor, Rb: torch.Tensor) -> torch.Tensor:
    cos = ((Ra.transpose(1, 2) @ Rb).diagonal(dim1=1, dim2=2).sum(-1) - 1) / 2
    return torch.rad2deg(torch.arccos(cos.clamp(-1, 1)))


def _inputs(x: torch.Tensor) -> torch.Tensor:
    # channels_last: oneDNN's convolutions run ~1.5x faster on a CPU in this layout (the model too)
    return x.float().div_(255).contiguous(memory_format=torch.channels_last)


class Trainer:
    def __init__(self, data: Tensors, n_weights: int, input_size: int, loss: VRPropLoss, config: TrainConfig,
                 run_dir: Path, weight_std: np.ndarray):
        torch.set_num_threads(config.threads)
        torch.manual_seed(config.seed)
        self.config, self.run_dir, self.loss = config, Path(run_dir), loss
        n_val = max(1, int(len(data) * config.val_fraction))
        self.train_set, self.val_set = data.subset(slice(0, len(data) - n_val)), data.subset(slice(len(data) - n_val, None))
        self.input_size = input_size
        self.model = VRPropNet(NetConfig(n_weights, input_size)).to(memory_format=torch.channels_last)
        self.opt = torch.optim.Adam(self.model.parameters(), lr=config.lr)
        self.weight_std = torch.as_tensor(weight_std, dtype=torch.float32)
        self.step, self.elapsed, self.budget = 0, 0.0, config.minutes * 60
        # best_val: validation vertex RMS (cm) of the best model, not its loss: the weights' term of the
        # loss over-fits first and would stop a model whose rotations are still improving.
        self.best_val, self.best_state = math.inf, None
        self.history = History()
        self.checkpoint = self.run_dir / "checkpoint.pt"

    # ---- checkpoints ----------------------------------------------------------------------------
    def save(self) -> None:
        self.run_dir.mkdir(parents=True, exist_ok=True)
        state = {"model": self.model.state_dict(), "opt": self.opt.state_dict(), "step": self.step,
                 "elapsed": self.elapsed, "budget": self.budget, "best_val": self.best_val, "best_state": self.best_state,
                 "history": asdict(self.history), "config": asdict(self.config),
                 "input_size": self.input_size, "best_by": "vertex_cm"}
        tmp = self.checkpoint.with_suffix(".tmp")
        torch.save(state, tmp)
        os.replace(tmp, self.checkpoint)  # a checkpoint is complete or absent, never half-written

    def resume(self) -> bool:
        if not self.checkpoint.exists():
            return False
        try:
            state = torch.load(self.checkpoint, map_location="cpu", weights_only=False)
            self.model.load_state_dict(state["model"])
            self.opt.load_state_dict(state["opt"])
        except Exception as e:
            raise TrainError(f"{self.checkpoint}: unreadable checkpoint ({type(e).__name__}: {e}); "
                             "delete it or pass --restart") from None
        # The encoder ends in average pooling, so any input size loads: only the record tells them apart.
        trained_at = state.get("input_size", self.input_size)
        if trained_at != self.input_size:
            raise TrainError(f"{self.checkpoint}: trained on {trained_at} px inputs, asked to go on at {self.input_size} px; "
                             f"pass --input-size {trained_at}, or --restart")
        self.step, self.elapsed = state["step"], state["elapsed"]
        self.best_val, self.best_state = state["best_val"], state["best_state"]
        self.history = History(**state["history"])
        if state.get("best_by") != "vertex_cm":  # an older run chose by loss: its best is no yardstick now
            self.best_val = math.inf
        self.budget = self.elapsed + self.config.minutes * 60  # a resumed run gets a budget of its own
        return True

    # ---- the loop -------------------------------------------------------------------------------
    def lr_at(self) -> float:
        if not self.config.cosine:
            return self.config.lr
        return self.config.lr * 0.5 * (1 + math.cos(math.pi * min(1.0, self.elapsed / self.budget)))

    @torch.no_grad()
    def recalibrate_batchnorm(self, batches: int = 16) -> None:
        """Sets every BatchNorm's running statistics to their average over `batches` training batches
        under the current weights. The running averages lag weights that move fast; at lr 1e-3 the
        lag alone turned a 51 degree model into an 84 degree one in eval mode (box, step 300)."""
        norms = [m for m in self.model.modules() if isinstance(m, torch.nn.modules.batchnorm._BatchNorm)]
        momenta = [m.momentum for m in norms]
        for m in norms:
            m.reset_running_stats()
            m.momentum = None  # cumulative average
        self.model.train()
        g = torch.Generator().manual_seed(self.step)
        for _ in range(batches):
            idx = torch.randint(0, len(self.train_set), (self.config.batch,), generator=g)
            self.model(_inputs(self.train_set.inputs[idx]))
        for m, momentum in zip(norms, momenta):
            m.momentum = momentum

    @torch.no_grad()
    def evaluate(self) -> tuple[float, float, float, float]:
        """Validation loss, rotation error (deg, mean), weight MAE, and vertex RMS (cm) of the coarse
        mesh posed by the prediction against the truth, position aside (as the paper's Table 1)."""
        self.recalibrate_batchnorm()
        self.model.eval()
        losses, rot, wmae, sq = [], [], [], []
        for start in range(0, len(self.val_set), 256):
            b = self.val_set.subset(slice(start, start + 256))
            pred = self.model(_inputs(b.inputs))
            total, _ = self.loss(pred, b)
            losses.append(float(total) * len(b))
            R = b.ray @ project_to_so3(pred[:, :9])
            rot.append(rotation_error_deg(R, b.R))
            sq.append(((self.loss.vertices(R, pred[:, 9:]) - self.loss.vertices(b.R, b.weights)) ** 2).sum(-1).mean(-1))
            if pred.shape[1] > 9:
                wmae.append(((pred[:, 9:] - b.weights) * self.weight_std).abs().mean(1))
        self.model.train()
        n = len(self.val_set)
        return (sum(losses) / n, float(torch.cat(rot).mean()),
                float(torch.cat(wmae).mean()) if wmae else 0.0, 100 * float(torch.cat(sq).mean().sqrt()))

    def run(self, progress=True) -> VRPropNet:
        from tqdm import tqdm
        rng = np.random.default_rng(self.config.seed + self.step)
        roll_rng = torch.Generator().manual_seed(self.config.seed + self.step)
        # In a terminal the bar redraws every second; into a log file, a line every 30 s.
        bar = tqdm(total=round(self.budget), initial=round(self.elapsed), unit="s", disable=not progress,
                   dynamic_ncols=True, file=sys.stderr, mininterval=1 if sys.stderr.isatty() else 30)
        self.model.train()
        order, cursor, seen, t_rate, last_save = rng.permutation(len(self.train_set)), 0, 0, time.monotonic(), time.monotonic()
        smoothed = None
        stopped_early = False
        while self.elapsed < self.budget:
            t0 = time.monotonic()
            if cursor + self.config.batch > len(order):
                order, cursor = rng.permutation(len(self.train_set)), 0
            b = self.train_set.subset(torch.as_tensor(order[cursor:cursor + self.config.batch]))
            cursor += self.config.batch
            if self.config.roll:
                b = random_roll(b, roll_rng)
            for g in self.opt.param_groups:
                g["lr"] = self.lr_at()
            pred = self.model(_inputs(b.inputs))
            total, parts = self.loss(pred, b)
            if not torch.isfinite(total):
                if self.best_state is not None:
                    self.model.load_state_dict(self.best_state)
                raise TrainError(f"loss became {float(total)} at step {self.step} ({parts}); the best model so far "
                                 f"was restored. Lower --lr, or check the dataset.")
            self.opt.zero_grad()
            total.backward()
            self.opt.step()
            self.step += 1
            seen += len(b)
            value = total.item()
            smoothed = value if smoothed is None else 0.98 * smoothed + 0.02 * value
            self.elapsed += time.monotonic() - t0
            if self.step % self.config.eval_every == 0:
                t_eval = time.monotonic()
                val, rot_deg, w_mae, vertex_cm = self.evaluate()
                self.history.steps.append(self.step)
                self.history.train.append(smoothed)
                self.history.val.append(val)
                self.history.val_rot_deg.append(rot_deg)
                self.history.val_w_mae.append(w_mae)
                self.history.val_vertex_cm.append(vertex_cm)
                if vertex_cm < self.best_val:
                    self.best_val, self.best_state = vertex_cm, copy.deepcopy(self.model.state_dict())
                stale = self.history.stale()
                self.elapsed += time.monotonic() - t_eval
                bar.write(f"step {self.step}: train loss {smoothed:.4f}, validation loss {val:.4f}, rotation "
                          f"{rot_deg:.1f} deg, weight MAE {w_mae:.3f}, vertex RMS {vertex_cm:.2f} cm", file=sys.stderr)
                if time.monotonic() - last_save > 60 or stale >= self.config.patience:
                    self.save()
                    last_save = time.monotonic()
                if stale >= self.config.patience:
                    stopped_early = True
                    break
            rate = seen / max(1e-9, time.monotonic() - t_rate)
            bar.n = round(self.elapsed)
            bar.set_postfix_str(f"step {self.step} loss {smoothed:.4f} best val {self.best_val:.2f} cm {rate:.0f} img/s",
                                refresh=False)
            bar.update(0)  # redraws at most every mininterval
        bar.close()
        if stopped_early:
            print(f"stopped early at step {self.step}: neither the validation vertex error nor the validation "
                  f"loss improved for {self.config.patience} evaluations", file=sys.stderr)
        self.save()
        if self.best_state is not None:
            self.model.load_state_dict(self.best_state)
        self.model.eval()
        return self.model.to(memory_format=torch.contiguous_format)

    def plot(self, png: Path) -> None:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        h = self.history
        fig, ax = plt.subplots(1, 3, figsize=(14, 3.5))
        ax[0].plot(h.steps, h.train, label="train (smoothed)")
        ax[0].plot(h.steps, h.val, label="validation")
        ax[0].set_yscale("log")
        ax[0].set_title("loss")
        ax[0].legend()
        ax[1].plot(h.steps, h.val_vertex_cm)
        best = h.best()
        if best is not None:
            ax[1].plot(h.steps[best], h.val_vertex_cm[best], "o", label=f"exported (step {h.steps[best]})")
            ax[1].legend()
        ax[1].set_title("validation vertex RMS (cm, position aside)")
        ax[2].plot(h.steps, h.val_rot_deg, label="rotation error (deg)")
        if any(h.val_w_mae):
            ax2 = ax[2].twinx()
            ax2.plot(h.steps, h.val_w_mae, "C1", label="weight MAE")
            ax2.set_ylabel("weight MAE")
        ax[2].set_ylabel("rotation error (deg)")
        ax[2].set_title("validation")
        for a in ax:
            a.set_xlabel("step")
        fig.tight_layout()
        fig.savefig(png, dpi=100)
        plt.close(fig)
