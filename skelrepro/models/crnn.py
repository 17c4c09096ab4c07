"""C-RNN, the temporal half of Skel-TNet (docs/protocol.md#c-rnn), as the official TensorFlow code builds it.

One GRU cell of 1024 units with a zero initial state. It never sees the observed frames
except the last one (the seed): from there it is fed either its own previous output
(free-running, how it is tested) or the ground-truth frame (teacher-forced). Per step:

    h' = GRU(x, h)
    y  = W_p h' + b_p                       (1024, linear: TF's OutputProjectionWrapper)
    z  = Drop(LReLU(W_1 y + b_1))           (512, dropout keep 0.5 in training)
    x' = x + W_2 z + b_2                    (the pose, residual)

The GRU follows TensorFlow's ``GRUCell``, which applies the reset gate to the state *before*
the candidate's matmul; ``torch.nn.GRU`` applies it after, so it is a different function:

    [r, u] = sigmoid(W_g [x; h] + b_g),   c = tanh(W_c [x; r * h] + b_c),   h' = u * h + (1 - u) * c

The converging loss (Table 5) trains both passes on the same batch:
``alpha * MSE(teacher-forced) + beta * MSE(free-running) + l2 * sum(|v|^2 / 2)`` over the two
decoder FCs only.
"""
from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import nn

from skelrepro.models.family import LRELU_SLOPE, CurveRun, Family, Forecaster, ModelConfig, dims
from skelrepro.models.gru_rollout import GRURollout, Layer, glorot, tf_gru_cell

ITERATIONS = 15_000  # the official driver's budget (per action)
# the decoder after the GRU: projection (linear), FC 512 (LReLU, dropout), FC to the pose
DECODER = (Layer(), Layer(lrelu=LRELU_SLOPE, dropout=True), Layer())


@dataclass(frozen=True)
class CRNNConfig(ModelConfig):
    """One C-RNN configuration. Defaults: the official code's values, except the weight
    of the free-running loss, which is the paper's (docs/protocol.md#c-rnn; where they
    differ: docs/deviations.md)."""

    observed: int = 10  # frames before the targets in a training window (only the last is fed)
    hidden: int = 1024
    projection: int = 1024
    fc: int = 512
    dropout: float = 0.5  # TF keep_prob 0.5, after the 512 layer only
    alpha: float = 1.0  # weight of the teacher-forced MSE
    beta: float = 0.1  # weight of the free-running MSE (paper; the official flags: 0.2)
    l2: float = 0.01  # over the decoder FCs (fc 512 and fc pose), weights and biases
    optimizer: str = "adam"  # the official code; the paper's text says gradient descent
    lr: float = 5e-5
    decay: float = 0.95  # lr x decay every decay_every steps
    decay_every: int = 10_000
    clip: float = 5.0  # global gradient norm, over every parameter
    bf16: bool = False  # training matmuls in bfloat16 (gru_rollout.py; ours, not the official)
    KEYED_WHEN_SET = ("bf16",)


VARIANTS: dict[str, CRNNConfig] = {
    "crnn": CRNNConfig(),
    "crnn_code_beta": CRNNConfig(beta=0.2),  # the official driver's flag value
    "crnn_sampling_loss": CRNNConfig(alpha=0.0, beta=1.0),  # Table 5's "C-RNN (w/o)"
    "crnn_sgd": CRNNConfig(optimizer="sgd"),  # the paper's text
    "crnn_bf16": CRNNConfig(bf16=True),  # the same C-RNN, its training matmuls in bfloat16
}


class CRNN(Forecaster):
    """One C-RNN on ``dim`` normalized pose dims (kernels stored (in, out), as in TF)."""

    def __init__(self, config: CRNNConfig, dim: int, generator: torch.Generator | None = None):
        super().__init__()
        self.config, self.dim = config, dim
        H, P, F_ = config.hidden, config.projection, config.fc
        self.w_g = glorot(dim + H, 2 * H, generator)
        self.b_g = nn.Parameter(torch.ones(2 * H))  # TF: gate bias 1.0 (start by keeping h)
        self.w_c = glorot(dim + H, H, generator)
        self.b_c = nn.Parameter(torch.zeros(H))
        self.w_p = glorot(H, P, generator)
        self.b_p = nn.Parameter(torch.zeros(P))
        self.w_1 = glorot(P, F_, generator)
        self.b_1 = nn.Parameter(torch.zeros(F_))
        self.w_2 = glorot(F_, dim, generator)
        self.b_2 = nn.Parameter(torch.zeros(dim))

    def step(self, x: torch.Tensor, h: torch.Tensor,
             keep: torch.Tensor | None = None) -> tuple[torch.Tensor, torch.Tensor]:
        """One frame: (pose x, state h) -> (next pose, next state); ``keep`` is a dropout
        mask already divided by the keep probability (None: no dropout)."""
        h = tf_gru_cell(x, h, self.w_g, self.b_g, self.w_c, self.b_c)
        z = F.leaky_relu((h @ self.w_p + self.b_p) @ self.w_1 + self.b_1, LRELU_SLOPE)
        if keep is not None:
            z = z * keep
        return x + z @ self.w_2 + self.b_2, h

    def rollout(self, seed: torch.Tensor, t_out: int, inputs: torch.Tensor | None = None,
                keep: torch.Tensor | None = None) -> torch.Tensor:
        """(B, dim) seed -> (B, t_out, dim). Free-running (each output fed back) when
        ``inputs`` is None; teacher-forced otherwise: input t is ``inputs[:, t]`` (the ground
        truth from the seed on: the frame before each target). ``keep``: (t_out, B, fc)
        dropout masks (:meth:`draw_keep`), None at test time."""
        h = seed.new_zeros(seed.shape[0], self.config.hidden)
        x, outs = seed, []
        for t in range(t_out):
            if inputs is not None:
                x = inputs[:, t]
            x, h = self.step(x, h, None if keep is None else keep[t])
            outs.append(x)
        return torch.stack(outs, dim=1)

    def predict(self, observed: torch.Tensor, t_out: int) -> torch.Tensor:
        """Test-time prediction: free-running from the last observed frame."""
        return self.rollout(observed[:, -1], t_out)

    def draw_keep(self, rows: int, t_out: int, generator: torch.Generator | None) -> torch.Tensor:
        """Dropout masks for a rollout of ``rows`` rows, one bulk draw: (t_out, rows, fc),
        kept units 1 / keep probability, dropped 0. Ones where dropout is off."""
        shape, keep = (t_out, rows, self.config.fc), 1.0 - self.config.dropout
        if not (self.training and self.config.dropout):
            return self.w_1.new_ones(shape)
        mask = torch.rand(shape, generator=generator, device=self.w_1.device) < keep
        return mask.to(self.w_1.dtype) / keep

    def l2_term(self) -> torch.Tensor:
        return 0.5 * sum((p ** 2).sum() for p in (self.w_1, self.b_1, self.w_2, self.b_2))

    def loss(self, window: torch.Tensor, t_out: int, generator: torch.Generator | None = None,
             hand_written: bool = True) -> torch.Tensor:
        """The converging loss on a batch of normalized windows (B, S + t_out, dim) whose
        last ``t_out`` frames are the targets and frame S - 1 the seed. Rows of one draw of
        dropout masks: the teacher-forced pass first, then the free-running one.
        ``hand_written`` runs both passes as one batch with the hand-written backward
        (gru_rollout.py); False: two autograd rollouts, the reference it is tested against."""
        c = self.config
        seed, target = window[:, -t_out - 1], window[:, -t_out:]
        given_in = window[:, -t_out - 1 : -1]  # the ground truth before each target, from the seed
        rows = [(given_in, t_out)] * bool(c.alpha) + [(given_in, 1)] * bool(c.beta)
        n = len(window) if c.alpha else 0
        keep = self.draw_keep(len(window) * len(rows), t_out, generator)
        if hand_written:
            inputs = torch.cat([r for r, _ in rows])
            given = tuple(g for r, g in rows for _ in range(len(r)))
            out = GRURollout.apply(inputs, given, keep, DECODER, c.bf16, self.w_g, self.b_g,
                                   self.w_c, self.b_c, self.w_p, self.b_p, self.w_1, self.b_1,
                                   self.w_2, self.b_2).transpose(0, 1)
            forced, free = out[:n], out[n:]
        else:
            forced = self.rollout(seed, t_out, given_in, keep[:, :n]) if c.alpha else None
            free = self.rollout(seed, t_out, keep=keep[:, n:]) if c.beta else None
        loss = c.l2 * self.l2_term()
        self.terms = {}  # the unweighted MSEs, for the training log (training/loop.py)
        if c.alpha:
            self.terms["mse_forced"] = F.mse_loss(forced, target)
            loss = loss + c.alpha * self.terms["mse_forced"]
        if c.beta:
            self.terms["mse_free"] = F.mse_loss(free, target)
            loss = loss + c.beta * self.terms["mse_free"]
        return loss

    def configure_optimizer(self) -> tuple[torch.optim.Optimizer, torch.optim.lr_scheduler.LRScheduler]:
        """Adam (TF defaults) or plain SGD, and the step decay of the official code. (TF's
        Adam adds epsilon to sqrt(v) before bias correction, torch's after: with eps 1e-8
        the two differ only where v is ~1e-16.)"""
        c = self.config
        if c.optimizer == "adam":
            # fused: one kernel over all 4.9M parameters (~3x faster than foreach here)
            opt = torch.optim.Adam(self.parameters(), lr=c.lr, betas=(0.9, 0.999), eps=1e-8,
                                   fused=True)
        elif c.optimizer == "sgd":
            opt = torch.optim.SGD(self.parameters(), lr=c.lr)
        else:
            raise ValueError(f"unknown optimizer {c.optimizer!r}; use adam or sgd")
        return opt, torch.optim.lr_scheduler.StepLR(opt, c.decay_every, c.decay)


def parameter_count(config: CRNNConfig, dim: int) -> int:
    H, P, F_ = config.hidden, config.projection, config.fc
    return ((dim + H) * 3 * H + 3 * H) + (H * P + P) + (P * F_ + F_) + (F_ * dim + dim)


FAMILY = Family("crnn", "C-RNN", VARIANTS, official_iterations=ITERATIONS,
                curve=CurveRun("04", "h36m", "walking", 10),  # short-term, the paper's first action
                exports=True,
                build=lambda b: CRNN(b.config, dims(b.dataset), b.generator))
