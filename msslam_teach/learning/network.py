"""The joist network and its training (thesis §4.2, Fig. 4.2).

A feed-forward network with one hidden layer of 50 tanh ("tan-sigmoid")
units and one linear output, trained by backpropagation on the squared error
between its output and the ±1 targets. The thesis trained with a learning
rate and momentum and stopped when the validation error stopped improving,
after at most 1,000 epochs (§4.3.1); :func:`train_network` does the same with
SGD and momentum (Adam is an option for the book's comparison), keeps the
weights of the best validation epoch, and returns the learning curve —
training, validation and test error per epoch, as the thesis plots them.

Training is deterministic for a given seed on the CPU: the weights are
initialised and the mini-batches shuffled from one ``torch.Generator``
seeded by the config, and no global random state is touched.

Speed: the layers are tiny, so the cost of a training step is the number
of torch calls, not arithmetic. The gradients are written out by hand
(:func:`backprop`) and handed to torch's multi-tensor optimizer, each
epoch shuffles the training set once and slices its batches, the three
error figures come from one batched forward under ``inference_mode``, and
torch runs on one thread. A 1,000-epoch bin run went from 20–29 s to about
ten (``msslam-teach bench --only learning``).
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass

import numpy as np
import torch
from torch import nn

OPTIMIZERS = ("sgd", "adam")


@dataclass(frozen=True)
class TrainConfig:
    """How the joist network is trained (thesis §4.2, §4.3.1).

    Parameters
    ----------
    hidden : int
        Hidden tanh units (thesis: 50).
    optimizer : str
        ``sgd`` (SGD with momentum, the thesis' learning rule) or ``adam``.
    learning_rate : float or None
        Step size; None picks 0.1 for SGD and 0.01 for Adam (see :attr:`lr`).
        With one-hot inputs each input weight is updated only by the samples
        in its bin, so small steps learn slowly. 0.1 with momentum 0.9 and
        batches of 64 trained all four encodings stably on the chapter's
        maps; 0.4 with batches of 256 diverged on the binary encoding.
    momentum : float
        Momentum of SGD (ignored by Adam).
    batch_size : int
        Mini-batch size; samples are reshuffled every epoch.
    max_epochs : int
        Upper limit on epochs (thesis: 1,000).
    patience : int
        Stop when the validation error has not improved for this many
        epochs; the weights of the best epoch are kept. 200, because the
        binary encoding on the rotated map sits on a "no joist anywhere"
        plateau for a hundred epochs or more before it finds the pattern.
        The named experiments on path data pass ``max_epochs`` instead (see
        :attr:`~msslam_teach.learning.experiments.JoistExperiment.stop_patience`):
        on few noisy readings the validation error stays at its noise floor
        while the network still improves.
    min_delta : float
        An improvement smaller than this does not reset the patience.
    seed : int
        Seeds initialisation and shuffling.
    threads : int or None
        CPU threads for torch during training (None: 1 — a network this
        small gains nothing from more, and two threads on a busy two-core
        machine ran slower than one). The previous setting is restored.
    """

    hidden: int = 50
    optimizer: str = "sgd"
    learning_rate: float | None = None
    momentum: float = 0.9
    batch_size: int = 64
    max_epochs: int = 1000
    patience: int = 200
    min_delta: float = 1e-5
    seed: int = 0
    threads: int | None = None

    def __post_init__(self):
        def whole(name, low):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < low:
                raise ValueError(f"train.{name} must be a whole number >= {low}, got {v!r}")

        whole("hidden", 1)
        whole("batch_size", 1)
        whole("max_epochs", 1)
        whole("patience", 1)
        whole("seed", 0)
        if self.threads is not None:
            whole("threads", 1)
        if self.optimizer not in OPTIMIZERS:
            raise ValueError(f"train.optimizer must be one of {', '.join(OPTIMIZERS)}, got {self.optimizer!r}")
        if self.learning_rate is not None and not (isinstance(self.learning_rate, (int, float)) and np.isfinite(self.learning_rate) and self.learning_rate > 0):
            raise ValueError(f"train.learning_rate must be a number > 0, got {self.learning_rate!r}")
        if not (isinstance(self.momentum, (int, float)) and 0 <= self.momentum < 1):
            raise ValueError(f"train.momentum must be in [0, 1), got {self.momentum!r}")
        if not (isinstance(self.min_delta, (int, float)) and np.isfinite(self.min_delta) and self.min_delta >= 0):
            raise ValueError(f"train.min_delta must be a number >= 0, got {self.min_delta!r}")

    @property
    def lr(self) -> float:
        """The learning rate in use: the given one, or 0.1 (SGD) / 0.01 (Adam)."""
        if self.learning_rate is not None:
            return float(self.learning_rate)
        return 0.1 if self.optimizer == "sgd" else 0.01

    def to_dict(self) -> dict:
        d = asdict(self)
        d["learning_rate"] = self.lr
        return d


class JoistNet(nn.Module):
    """``width`` inputs -> ``hidden`` tanh units -> 1 linear output (thesis Fig. 4.2)."""

    def __init__(self, width: int, hidden: int = 50, generator: torch.Generator | None = None):
        super().__init__()
        self.hidden = nn.Linear(width, hidden)
        self.out = nn.Linear(hidden, 1)
        for layer in (self.hidden, self.out):
            bound = 1.0 / np.sqrt(layer.in_features)
            nn.init.uniform_(layer.weight, -bound, bound, generator=generator)
            nn.init.uniform_(layer.bias, -bound, bound, generator=generator)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.out(torch.tanh(self.hidden(x))).squeeze(-1)


@dataclass
class TrainResult:
    """A trained network and how it got there.

    Attributes
    ----------
    model : JoistNet
        With the weights of the best validation epoch.
    curve : (E, 3) array
        Mean squared error on the training, validation and test sets after
        each epoch (row 0 is the untrained network).
    best_epoch : int
        Epoch whose weights were kept.
    epochs : int
        Epochs run (early stopping may end before ``max_epochs``).
    seconds : float
        Wall-clock training time.
    stopped_early : bool
    """

    model: JoistNet
    curve: np.ndarray
    best_epoch: int
    epochs: int
    seconds: float
    stopped_early: bool


def _tensors(name, X, t):
    if not isinstance(X, torch.Tensor):
        X = torch.as_tensor(np.asarray(X, dtype=np.float32))
    t = torch.as_tensor(np.asarray(t, dtype=np.float32))
    if X.ndim != 2 or len(X) == 0:
        raise ValueError(f"{name} inputs must be a non-empty (N, width) array, got shape {tuple(X.shape)} (an empty data set cannot be learned)")
    if t.shape != (len(X),):
        raise ValueError(f"{name} targets must have shape ({len(X)},), got {tuple(t.shape)}")
    if not torch.isfinite(t).all():
        bad = int(torch.nonzero(~torch.isfinite(t))[0, 0])
        raise ValueError(f"{name} target {bad} is {float(t[bad])!r}; targets must be finite (+1 joist, -1 none)")
    if not torch.isfinite(X).all():
        raise ValueError(f"{name} inputs contain values that are not finite")
    return X.to(torch.float32), t


def train_network(train, val, test=None, config: TrainConfig | None = None, progress: bool = False) -> TrainResult:
    """Train a :class:`JoistNet` with early stopping (thesis §4.2, §4.3.1).

    Parameters
    ----------
    train, val : (inputs, targets)
        Encoded inputs ``(N, width)`` and targets ``(N,)`` (±1 scale) of the
        training and validation sets. The validation error decides when to
        stop and which weights to keep.
    test : (inputs, targets) or None
        Monitored only, as in the thesis' plots.
    config : TrainConfig
    progress : bool
        Show a tqdm bar over epochs.

    Returns
    -------
    TrainResult
    """
    config = config or TrainConfig()
    Xtr, ttr = _tensors("training", *train)
    Xva, tva = _tensors("validation", *val)
    Xte, tte = _tensors("test", *test) if test is not None else (None, None)
    width = Xtr.shape[1]
    for name, X in (("validation", Xva), ("test", Xte)):
        if X is not None and X.shape[1] != width:
            raise ValueError(f"{name} inputs have width {X.shape[1]}, training inputs {width}")

    threads = config.threads or 1
    old_threads = torch.get_num_threads()
    torch.set_num_threads(threads)
    try:
        return _train(Xtr, ttr, Xva, tva, Xte, tte, config, progress)
    finally:
        torch.set_num_threads(old_threads)


def backprop(model: JoistNet, X: torch.Tensor, t: torch.Tensor) -> tuple[torch.Tensor, ...]:
    """Gradients of the mean squared error of ``model`` on one batch, by backpropagation.

    The network is small and fixed (inputs -> tanh layer -> linear output),
    so the chain rule is written out instead of taping every operation for
    autograd; on a batch of 64 that is about four times faster and gives
    the same gradients to float rounding (a test compares them). With
    ``a = X W1ᵀ + b1``, ``h = tanh(a)``, ``y = h w2ᵀ + b2`` and
    ``E = mean((y - t)²)``:

    ``e = 2 (y - t) / B``, ``∂E/∂w2 = eᵀ h``, ``∂E/∂b2 = Σ e``,
    ``δ = (e w2) ⊙ (1 - h²)``, ``∂E/∂W1 = δᵀ X``, ``∂E/∂b1 = Σ δ``.

    Parameters
    ----------
    model : JoistNet
    X : (B, width) tensor
        Encoded inputs of the batch.
    t : (B,) tensor
        Targets (±1 scale).

    Returns
    -------
    (∂E/∂W1, ∂E/∂b1, ∂E/∂w2, ∂E/∂b2), in the order of ``model.parameters()``.
    """
    W1, b1 = model.hidden.weight.detach(), model.hidden.bias.detach()
    w2, b2 = model.out.weight.detach(), model.out.bias.detach()
    return _gradients(W1.t(), b1, w2[0], b2, X, t)


def _gradients(W1t, b1, w2, b2, X, t):
    """:func:`backprop` on the bare tensors: ``W1t`` (width, H), ``b1`` (H,), ``w2`` (H,), ``b2`` (1,)."""
    h = torch.tanh(torch.addmm(b1, X, W1t))
    e = torch.mv(h, w2).add_(b2).sub_(t).mul_(2.0 / len(X))
    delta = torch.outer(e, w2).mul_(1.0 - h * h)
    return torch.mm(delta.t(), X), delta.sum(0), torch.mv(h.t(), e).unsqueeze(0), e.sum(0, keepdim=True)


class _Optimizer:
    """A ``torch.optim`` optimizer fed with the gradients of :func:`backprop`.

    SGD with momentum is ``torch.optim.SGD`` (its multi-tensor path), Adam
    is ``torch.optim.Adam`` (its fused CPU kernel where torch has one). The
    gradients are handed over as ``.grad`` instead of coming from autograd;
    the update is torch's own, so a test can compare it with a plain
    autograd + ``torch.optim`` run step for step.
    """

    def __init__(self, params, config):
        self.params = params
        if config.optimizer == "sgd":
            self.opt = torch.optim.SGD(params, lr=config.lr, momentum=config.momentum, foreach=True)
        else:
            try:
                self.opt = torch.optim.Adam(params, lr=config.lr, fused=True)
            except (RuntimeError, TypeError, ValueError):
                self.opt = torch.optim.Adam(params, lr=config.lr)

    def step(self, grads):
        for p, g in zip(self.params, grads):
            p.grad = g
        self.opt.step()


def _train(Xtr, ttr, Xva, tva, Xte, tte, config, progress):
    from tqdm import tqdm

    gen = torch.Generator().manual_seed(int(config.seed))
    model = JoistNet(Xtr.shape[1], config.hidden, generator=gen)
    params = list(model.parameters())
    # views sharing the parameters' storage, so the in-place updates reach them
    W1t, b1, w2, b2 = model.hidden.weight.detach().t(), model.hidden.bias.detach(), model.out.weight.detach()[0], model.out.bias.detach()
    opt = _Optimizer(params, config)
    n = len(Xtr)
    bs = min(config.batch_size, n)

    # the three sets in one batched forward per epoch; their errors as one (3,) tensor
    sets = [(Xtr, ttr), (Xva, tva)] + ([(Xte, tte)] if Xte is not None else [])
    X_all = torch.cat([X for X, _ in sets])
    t_all = torch.cat([t for _, t in sets])
    which = torch.cat([torch.full((len(X),), i, dtype=torch.int64) for i, (X, _) in enumerate(sets)])
    counts = torch.tensor([len(X) for X, _ in sets], dtype=torch.float32)

    def errors() -> list:
        with torch.inference_mode():
            sq = (model(X_all) - t_all) ** 2
            row = torch.zeros(len(sets)).index_add_(0, which, sq).div_(counts).tolist()
        return row + [float("nan")] * (3 - len(row))

    t0 = time.perf_counter()
    curve = [errors()]
    best_val, best_epoch = curve[0][1], 0
    best_state = [p.detach().clone() for p in params]
    stopped = False
    bar = tqdm(range(1, config.max_epochs + 1), desc="training", unit="epoch", disable=not progress, leave=False)
    for epoch in bar:
        perm = torch.randperm(n, generator=gen)
        with torch.no_grad():
            for Xb, tb in zip(Xtr.index_select(0, perm).split(bs), ttr.index_select(0, perm).split(bs)):
                opt.step(_gradients(W1t, b1, w2, b2, Xb, tb))
        row = errors()
        curve.append(row)
        if not np.isfinite(row[0]):
            raise ValueError(f"training diverged at epoch {epoch} (error {row[0]!r}); lower train.learning_rate (now {config.lr:g})")
        if row[1] < best_val - config.min_delta:
            best_val, best_epoch = row[1], epoch
            with torch.no_grad():
                for b, p in zip(best_state, params):
                    b.copy_(p)
        if progress:
            bar.set_postfix(train=f"{row[0]:.3f}", val=f"{row[1]:.3f}", best=best_epoch)
        if epoch - best_epoch >= config.patience:
            stopped = True
            break
    bar.close()
    with torch.no_grad():
        for p, b in zip(params, best_state):
            p.copy_(b)
    model.eval()
    return TrainResult(model, np.asarray(curve), best_epoch, len(curve) - 1, time.perf_counter() - t0, stopped)
