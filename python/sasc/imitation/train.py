"""Behaviour cloning of pi_il: seeded, validated by trajectory, early-stopped.

The paper trains its classifier with categorical cross-entropy and RMSprop
(Section 4.2.3). Here: inputs are normalised with the training split's
statistics; with two per-axis heads the loss is the sum of the two axes'
cross-entropies. Demonstrations are split into training and validation sets
by trajectory (steps of one flight are strongly correlated, so a split by step
would leak and make validation loss meaningless for early stopping). Training
stops once the validation loss has not improved for ``patience`` epochs, and
the best epoch's weights are kept.
"""

from __future__ import annotations

import contextlib
import math
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
import torch
from torch import nn

from sasc.errors import InvalidArgumentError
from sasc.imitation.dataset import Demonstrations
from sasc.imitation.policy import BCNet, ILPolicy, PolicyConfig, check_states


@dataclass(frozen=True)
class TrainConfig:
    """Training hyper-parameters.

    Args:
        epochs: maximum number of passes over the training split.
        batch_size: minibatch size.
        lr: RMSprop learning rate.
        seed: seeds the split, the initial weights and the minibatch order.
        val_fraction: share of trajectories held out for validation (at least
            one when there are two or more trajectories; 0 disables early stopping).
        patience: epochs without validation improvement before stopping.
        min_delta: an improvement must lower the validation loss by this much.
        policy: the network architecture.
        threads: torch intra-op threads while training (1: the network is too
            small to gain from more; the previous setting is restored).
    """

    epochs: int = 200
    batch_size: int = 1024
    lr: float = 1e-3
    seed: int = 0
    val_fraction: float = 0.2
    patience: int = 15
    min_delta: float = 1e-4
    policy: PolicyConfig = field(default_factory=PolicyConfig)
    threads: int = 1

    def __post_init__(self) -> None:
        if self.epochs < 1:
            raise InvalidArgumentError(f"epochs: expected >= 1, got {self.epochs}")
        if self.batch_size < 1:
            raise InvalidArgumentError(f"batch_size: expected >= 1, got {self.batch_size}")
        if not (self.lr > 0 and math.isfinite(self.lr)):
            raise InvalidArgumentError(f"lr: expected a positive number, got {self.lr}")
        if not 0.0 <= self.val_fraction < 1.0:
            raise InvalidArgumentError(f"val_fraction: expected in [0, 1), got {self.val_fraction}")
        if self.threads < 1:
            raise InvalidArgumentError(f"threads: expected >= 1, got {self.threads}")
        if self.patience < 1:
            raise InvalidArgumentError(f"patience: expected >= 1, got {self.patience}")


@dataclass
class TrainResult:
    """The trained policy and its learning curve.

    Attributes:
        policy: the best-validation policy (its metadata holds everything below).
        history: one dict per epoch: ``epoch``, ``train_loss``, ``val_loss``,
            ``val_accuracy`` (mean per-axis accuracy; NaN without validation).
        train_ids, val_ids: trial ids of the two splits.
    """

    policy: ILPolicy
    history: list[dict[str, float]]
    train_ids: list[str]
    val_ids: list[str]


def split_by_trajectory(
    n_traj: int, val_fraction: float, seed: int
) -> tuple[np.ndarray, np.ndarray]:
    """Seeded split of trajectory indices into (train, validation).

    Returns:
        Two sorted index arrays; validation is empty if ``n_traj < 2`` or
        ``val_fraction == 0``.
    """
    perm = np.random.default_rng(seed).permutation(n_traj)
    n_val = 0 if n_traj < 2 or val_fraction == 0 else max(1, round(val_fraction * n_traj))
    n_val = min(n_val, n_traj - 1)
    return np.sort(perm[n_val:]), np.sort(perm[:n_val])


def targets(config: PolicyConfig, actions: np.ndarray) -> np.ndarray:
    """Class targets for actions ``(n, 2)``: ``(n, 2)`` per axis or ``(n,)`` joint."""
    d = config.discretisation
    c = d.to_class(actions)
    return c if config.head == "factored" else d.joint(c)


def loss_fn(config: PolicyConfig, logits: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
    """Categorical cross-entropy (summed over the two heads when factored)."""
    if config.head == "joint":
        return nn.functional.cross_entropy(logits, y)
    n = len(config.values)
    return nn.functional.cross_entropy(logits[:, :n], y[:, 0]) + nn.functional.cross_entropy(
        logits[:, n:], y[:, 1]
    )


def accuracy(policy: ILPolicy, states: np.ndarray, actions: np.ndarray) -> dict[str, float]:
    """Agreement of the policy's classes with the discretised labels.

    Returns:
        ``{"main", "side", "mean", "both"}``: per-axis accuracy, their mean, and
        the share of states where both axes are right.
    """
    want = policy.config.discretisation.to_class(actions)
    got = policy.classes(states)
    hit = got == want
    return {
        "main": float(hit[:, 0].mean()),
        "side": float(hit[:, 1].mean()),
        "mean": float(hit.mean()),
        "both": float(hit.all(axis=1).mean()),
    }


@contextlib.contextmanager
def _deterministic(threads: int):
    """Deterministic kernels and ``threads`` intra-op threads, restored afterwards.

    The network is tiny (a few thousand weights): a minibatch step is far too small
    to split over threads, and on a loaded machine torch's extra threads spin
    (measured on 2 shared cores: 16 s/epoch with 2 threads vs 0.9 s with 1).
    """
    was = torch.are_deterministic_algorithms_enabled()
    was_threads = torch.get_num_threads()
    torch.use_deterministic_algorithms(True)
    torch.set_num_threads(threads)
    try:
        yield
    finally:
        torch.use_deterministic_algorithms(was)
        torch.set_num_threads(was_threads)


def _check(demos: Demonstrations) -> None:
    if len(demos) == 0:
        raise InvalidArgumentError(
            "demos: the demonstration set is empty (no successful trials matched the filters?)"
        )
    check_states(demos.states, "demos.states")
    a = np.asarray(demos.actions)
    if a.shape != (len(demos), 2) or not np.all(np.isfinite(a)):
        raise InvalidArgumentError(
            f"demos.actions: expected finite values of shape ({len(demos)}, 2), got {a.shape}"
        )
    if np.asarray(demos.traj_index).shape != (len(demos),):
        raise InvalidArgumentError("demos.traj_index: expected one trajectory index per step")


def train_policy(
    demos: Demonstrations, config: TrainConfig | None = None, *, progress: bool = True
) -> TrainResult:
    """Behaviour-clones pi_il from demonstrations.

    Args:
        demos: the demonstrations (see :func:`sasc.imitation.dataset.load_demonstrations`).
        config: hyper-parameters (defaults: the paper's network, RMSprop).
        progress: show a tqdm bar with the losses.

    Returns:
        The best-validation policy and its learning curve.

    Raises:
        InvalidArgumentError: empty set, non-finite or wrongly shaped data.
    """
    config = config or TrainConfig()
    _check(demos)
    pcfg = config.policy
    n_traj = int(np.max(demos.traj_index)) + 1
    tr_idx, va_idx = split_by_trajectory(n_traj, config.val_fraction, config.seed)
    tr_mask = np.isin(demos.traj_index, tr_idx)
    va_mask = np.isin(demos.traj_index, va_idx)
    xs_tr, xs_va = demos.states[tr_mask], demos.states[va_mask]
    y_tr, y_va = targets(pcfg, demos.actions[tr_mask]), targets(pcfg, demos.actions[va_mask])

    mean = xs_tr.mean(axis=0)
    std = xs_tr.std(axis=0)
    std = np.where(std > 1e-6, std, 1.0)  # a constant feature is left unscaled

    with _deterministic(config.threads):
        torch.manual_seed(config.seed)
        gen = torch.Generator().manual_seed(config.seed)
        net = BCNet(pcfg, mean, std)
        opt = torch.optim.RMSprop(net.parameters(), lr=config.lr)
        X_tr = torch.as_tensor(xs_tr, dtype=torch.float32)
        Y_tr = torch.as_tensor(y_tr)
        X_va = torch.as_tensor(xs_va, dtype=torch.float32)
        Y_va = torch.as_tensor(y_va)
        history: list[dict[str, float]] = []
        best = (math.inf, 0, {k: v.clone() for k, v in net.state_dict().items()})
        bar = _bar(config.epochs, progress)
        for epoch in range(1, config.epochs + 1):
            net.train()
            order = torch.randperm(X_tr.shape[0], generator=gen)
            total = 0.0
            for start in range(0, X_tr.shape[0], config.batch_size):
                b = order[start : start + config.batch_size]
                opt.zero_grad()
                loss = loss_fn(pcfg, net(X_tr[b]), Y_tr[b])
                loss.backward()
                opt.step()
                total += float(loss.detach()) * len(b)
            rec = {"epoch": epoch, "train_loss": total / X_tr.shape[0]}
            rec.update(_validate(net, pcfg, X_va, Y_va))
            history.append(rec)
            score = rec["val_loss"] if X_va.shape[0] else rec["train_loss"]
            if score < best[0] - config.min_delta:
                best = (score, epoch, {k: v.clone() for k, v in net.state_dict().items()})
            if bar is not None:
                bar.update(1)
                bar.set_postfix(train=f"{rec['train_loss']:.3f}", val=f"{rec['val_loss']:.3f}")
            if X_va.shape[0] and epoch - best[1] >= config.patience:
                break
        if bar is not None:
            bar.close()
        net.load_state_dict(best[2])
        net.eval()

    ids = [t.trial_id for t in demos.trajectories]
    train_ids = [ids[i] for i in tr_idx]
    val_ids = [ids[i] for i in va_idx]
    metadata: dict[str, Any] = {
        "algorithm": "behaviour cloning (categorical cross-entropy, RMSprop)",
        "config": {k: v for k, v in asdict(config).items() if k != "policy"},
        "label": demos.label,
        "filters": demos.filters,
        "envs": demos.envs,
        "epochs_run": len(history),
        "best_epoch": best[1],
        "best_score": best[0],
        "early_stopping": bool(X_va.shape[0]),
        "n_train_steps": int(X_tr.shape[0]),
        "n_val_steps": int(X_va.shape[0]),
        "train_ids": train_ids,
        "val_ids": val_ids,
        "torch_version": torch.__version__,
        "history": history,
    }
    policy = ILPolicy(net=net, config=pcfg, metadata=metadata)
    if X_va.shape[0]:
        metadata["val_accuracy"] = accuracy(policy, xs_va, demos.actions[va_mask])
    return TrainResult(policy=policy, history=history, train_ids=train_ids, val_ids=val_ids)


def _validate(net: BCNet, pcfg: PolicyConfig, X: torch.Tensor, Y: torch.Tensor) -> dict:
    if X.shape[0] == 0:
        return {"val_loss": math.nan, "val_accuracy": math.nan}
    net.eval()
    with torch.no_grad():
        logits = net(X)
        loss = float(loss_fn(pcfg, logits, Y))
        n = len(pcfg.values)
        if pcfg.head == "factored":
            pred = torch.stack([logits[:, :n].argmax(1), logits[:, n:].argmax(1)], 1)
            acc = float((pred == Y).double().mean())
        else:
            acc = float((logits.argmax(1) == Y).double().mean())
    return {"val_loss": loss, "val_accuracy": acc}


def _bar(total: int, enabled: bool):
    if not enabled:
        return None
    from tqdm.auto import tqdm

    return tqdm(total=total, desc="train pi_il", unit="epoch")


__all__ = [
    "TrainConfig",
    "TrainResult",
    "accuracy",
    "loss_fn",
    "split_by_trajectory",
    "targets",
    "train_policy",
]
